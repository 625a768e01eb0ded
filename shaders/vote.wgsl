// The VoteKernel on the GPU: the same integer semantics as `src/vote/` (see its module doc).
// One workgroup per anchor at a time (grid-stride over anchors), its two velocity histograms in
// workgroup memory, the partners split evenly over the 64 invocations; then each side's
// triangle sums built once in place of its counts, as the CPU's fast path does, an anchor whose
// best two sums cannot reach the floor skipped, and the peak found by a workgroup reduction
// with the CPU's tie rule.

struct Params {
    n_bins: u32,
    bin_width: u32,
    half: u32,
    min_dt: u32,
    max_curv: u32,
    n_anchors: u32,
    // The lowest score wanted: an anchor below it reports (0, 0).
    floor: u32,
    _pad: u32,
}

const WG: u32 = 64u;

@group(0) @binding(0) var<uniform> params: Params;
@group(0) @binding(1) var<storage, read> tq: array<i32>;
@group(0) @binding(2) var<storage, read> yq: array<i32>;
@group(0) @binding(3) var<storage, read> anchors: array<u32>;
@group(0) @binding(4) var<storage, read> part: array<vec4<u32>>;
// `vote`: score and rank per anchor. `histograms`: 2 * n_bins counts per anchor.
@group(0) @binding(5) var<storage, read_write> result: array<u32>;

// Two sides of `n_bins` bins and, once summed, their triangle sums at bins -1 ..= n_bins (the
// only ones that can be nonzero): 2 (n_bins + 2) counts. The pipeline sets the length for the
// largest `n_bins` it serves (`src/vote/gpu.rs`), so a small histogram leaves the rest of the
// workgroup memory to other workgroups; at MAX_BINS (src/vote/spec.rs) 16.4 KiB of the 32 KiB a
// workgroup may hold.
override HIST: u32 = 4100u;
var<workgroup> hist: array<atomic<u32>, HIST>;
var<workgroup> best_s: array<u32, 64>;
var<workgroup> best_r: array<u32, 64>;
// Each side's largest triangle sum: an upper bound on the anchor's score.
var<workgroup> side_max: array<atomic<u32>, 2>;

// Floor division for b > 0 (WGSL's `/` truncates towards zero).
fn floor_div(a: i32, b: i32) -> i32 {
    let q = a / b;
    return select(q, q - 1, (a % b != 0) && (a < 0));
}

// The bin a partner votes for, or -1 when out of range: `floor(floor(v / |dt|) / w)` of the
// specification in one division, `floor(v / (|dt| w))`, equal for positive divisors (the
// product stays far inside i32: |dt| <= 2 half, w a few quanta).
fn vote_bin(dy: i32, dt: i32) -> i32 {
    let sgn = select(-1, 1, dt > 0);
    let k = floor_div(dy * i32(params.half) * sgn, abs(dt) * i32(params.bin_width))
        + i32(params.n_bins / 2u);
    return select(-1, k, k >= 0 && k < i32(params.n_bins));
}

fn accumulate(a: u32, lid: u32) {
    let nb = params.n_bins;
    for (var b = lid; b < 2u * nb; b += WG) {
        atomicStore(&hist[b], 0u);
    }
    workgroupBarrier();
    let i = anchors[a];
    let ti = tq[i];
    let yi = yq[i];
    let r = part[a];
    for (var j = r.x + lid; j < r.y; j += WG) {
        let k = vote_bin(yq[j] - yi, tq[j] - ti);
        if (k >= 0) {
            atomicAdd(&hist[u32(k)], 1u);
        }
    }
    for (var j = r.z + lid; j < r.w; j += WG) {
        let k = vote_bin(yq[j] - yi, tq[j] - ti);
        if (k >= 0) {
            atomicAdd(&hist[nb + u32(k)], 1u);
        }
    }
    workgroupBarrier();
}

fn at(side: u32, m: i32) -> u32 {
    if (m < 0 || m >= i32(params.n_bins)) {
        return 0u;
    }
    return atomicLoad(&hist[side * params.n_bins + u32(m)]);
}

fn tri(side: u32, m: i32) -> u32 {
    return at(side, m - 1) + 2u * at(side, m) + at(side, m + 1);
}

// The counts replaced by their triangle sums, side `s` bin `m` (for m in -1 ..= n_bins) at
// `s * (n_bins + 2) + m + 1`; each side's largest into `side_max`. Every invocation reads its
// bins' sums before any is written back.
fn to_triangles(lid: u32) {
    let nb = params.n_bins;
    let width = nb + 2u;
    var sums: array<u32, 65>;
    var n = 0u;
    for (var b = lid; b < 2u * width; b += WG) {
        let side = b / width;
        sums[n] = tri(side, i32(b % width) - 1);
        n += 1u;
    }
    if (lid < 2u) {
        atomicStore(&side_max[lid], 0u);
    }
    workgroupBarrier();
    n = 0u;
    for (var b = lid; b < 2u * width; b += WG) {
        atomicStore(&hist[b], sums[n]);
        atomicMax(&side_max[b / width], sums[n]);
        n += 1u;
    }
    workgroupBarrier();
}

// A triangle sum after `to_triangles`: zero outside -1 ..= n_bins.
fn summed(side: u32, m: i32) -> u32 {
    if (m < -1 || m > i32(params.n_bins)) {
        return 0u;
    }
    return atomicLoad(&hist[side * (params.n_bins + 2u) + u32(m + 1)]);
}

fn better(s: u32, r: u32, bs: u32, br: u32) -> bool {
    return s > bs || (s == bs && r < br);
}

@compute @workgroup_size(64)
fn vote(@builtin(workgroup_id) wid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>, @builtin(local_invocation_id) lid3: vec3<u32>) {
    let lid = lid3.x;
    let nb = params.n_bins;
    let n_offsets = 2u * params.max_curv + 1u;
    for (var a = wid.x; a < params.n_anchors; a += nwg.x) {
        accumulate(a, lid);
        to_triangles(lid);
        var bs = 0u;
        var br = 0u;
        // No candidate can reach the floor: the anchor reports (0, 0) as a scan would.
        let bound = atomicLoad(&side_max[0]) + atomicLoad(&side_max[1]);
        let scan = select(0u, n_offsets * nb, bound >= params.floor);
        for (var e = lid; e < scan; e += WG) {
            // e enumerates (order, k); order 0, 1, 2, ... is c = 0, -1, 1, ...
            let o = e / nb;
            let k = i32(e % nb);
            let c = select(i32(o / 2u), -i32((o + 1u) / 2u), o % 2u == 1u);
            let s = summed(0u, k - c) + summed(1u, k + c);
            if (better(s, e, bs, br)) {
                bs = s;
                br = e;
            }
        }
        best_s[lid] = bs;
        best_r[lid] = br;
        workgroupBarrier();
        for (var stride = WG / 2u; stride > 0u; stride /= 2u) {
            if (lid < stride && better(best_s[lid + stride], best_r[lid + stride], best_s[lid], best_r[lid])) {
                best_s[lid] = best_s[lid + stride];
                best_r[lid] = best_r[lid + stride];
            }
            workgroupBarrier();
        }
        if (lid == 0u) {
            let kept = best_s[0] >= params.floor;
            result[2u * a] = select(0u, best_s[0], kept);
            result[2u * a + 1u] = select(0u, best_r[0], kept);
        }
        workgroupBarrier();
    }
}

@compute @workgroup_size(64)
fn histograms(@builtin(workgroup_id) wid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>, @builtin(local_invocation_id) lid3: vec3<u32>) {
    let lid = lid3.x;
    let nb = params.n_bins;
    for (var a = wid.x; a < params.n_anchors; a += nwg.x) {
        accumulate(a, lid);
        for (var b = lid; b < 2u * nb; b += WG) {
            result[a * 2u * nb + b] = atomicLoad(&hist[b]);
        }
        workgroupBarrier();
    }
}
