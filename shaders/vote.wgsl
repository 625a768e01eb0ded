// The VoteKernel on the GPU: the same integer semantics as `src/vote/` (see its module doc), and
// the work of the CPU's fast path (`src/vote/cpu.rs`). One workgroup per anchor at a time
// (grid-stride over anchors), its two velocity histograms in workgroup memory. A side with few
// partners is split evenly over the WG invocations; one with many is voted by the range bands
// of the chunks it spans (`src/vote/chunks.rs`), a chunk an invocation. The triangle sums are
// then built a tile of bins at a time into workgroup memory, and the candidates scored one of
// two ways, chosen from the anchor's partner count:
// - sparse, where few bins can hold votes: the votes list the bins they touch, only the sums
//   next to those are built (the tile is zero elsewhere), and only the candidates next to them
//   are scored (the rest score zero);
// - dense: every sum and every candidate.
// Either way an anchor whose two sides' largest triangle sums cannot reach the floor is skipped,
// and the best (score, rank) is reduced by two workgroup atomics with the CPU's tie rule.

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
    // The photons this dispatch holds (the length of `tq`, `yq` and `chunked`).
    n_photons: u32,
    _pad1: u32,
    _pad2: u32,
    _pad3: u32,
}

// Invocations a workgroup: the host's `lanes` (`src/vote/gpu.rs`), 64 on a GPU.
override WG: u32 = 64u;
// Photons per chunk and the partners from which a side is voted by bands: `src/vote/chunks.rs`'s,
// which a test holds equal.
const CHUNK: u32 = 32u;
const LONG: u32 = 64u;

@group(0) @binding(0) var<uniform> params: Params;
@group(0) @binding(1) var<storage, read> tq: array<i32>;
@group(0) @binding(2) var<storage, read> yq: array<i32>;
@group(0) @binding(3) var<storage, read> anchors: array<u32>;
@group(0) @binding(4) var<storage, read> part: array<vec4<u32>>;
// Each chunk's photons in ascending range: (range, time, index, 0).
@group(0) @binding(5) var<storage, read> chunked: array<vec4<i32>>;
// Each chunk's earliest and latest time.
@group(0) @binding(6) var<storage, read> bounds: array<vec2<i32>>;
// A chunk's band half-width at each time offset 0 ..= half.
@group(0) @binding(7) var<storage, read> bands: array<i32>;
// `vote`: score and rank per anchor. `histograms`: 2 * n_bins counts per anchor.
@group(0) @binding(8) var<storage, read_write> result: array<u32>;

// Two sides of `n_bins` counts. The pipeline sets the length for the largest `n_bins` it serves
// (`src/vote/gpu.rs`), so a small histogram leaves the rest of the workgroup memory to other
// workgroups. Zero between anchors (and, as all workgroup memory, at the start).
override HIST: u32 = 4096u;
var<workgroup> hist: array<atomic<u32>, HIST>;
// The bins the sparse path's votes touched, each once, as side << 16 | bin: at most one a
// partner, so `n_bins / SPARSE` of the largest `n_bins` the pipeline serves.
override TOUCHED: u32 = 256u;
var<workgroup> touched: array<u32, TOUCHED>;
var<workgroup> n_touched: atomic<u32>;
// A tile of triangle sums, two rows (before, after) of `TILE_ROW`: `TILE` bins and `MAX_CURV`
// on either side. Atomic, as the sparse path's votes add into it; zero between anchors.
override TILE: u32 = 512u;
override TILE_ROW: u32 = 528u;
var<workgroup> tile: array<atomic<u32>, 2u * TILE_ROW>;
// Each side's largest triangle sum: an upper bound on the anchor's score.
var<workgroup> side_max: array<atomic<u32>, 2>;
// The best score, then the smallest rank among the candidates that reach it.
var<workgroup> best_score: atomic<u32>;
var<workgroup> best_rank: atomic<u32>;

// An anchor takes the sparse path where SPARSE times its partners are fewer than its bins:
// `src/vote/gpu.rs`'s, which says why and sizes `touched` by it (a test holds them equal).
const SPARSE: u32 = 2u;

// Floor division for b > 0 (WGSL's `/` truncates towards zero), with one division.
fn floor_div(a: i32, b: i32) -> i32 {
    let q = a / b;
    return select(q, q - 1, (q * b != a) && (a < 0));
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

fn vote_into(side: u32, dy: i32, dt: i32, sparse: bool) {
    let k = vote_bin(dy, dt);
    if (k >= 0) {
        let before = atomicAdd(&hist[side * params.n_bins + u32(k)], 1u);
        if (sparse && before == 0u) {
            touched[atomicAdd(&n_touched, 1u)] = (side << 16u) | u32(k);
        }
    }
}

// One side's partners `lo..hi`: one by one, or where they are many, by the band of each chunk
// they lie in, photons of a chunk at an end of the range that lie outside it passed over by
// index.
fn vote_side(side: u32, lo: u32, hi: u32, ti: i32, yi: i32, lid: u32, sparse: bool) {
    if (hi - lo < LONG) {
        for (var j = lo + lid; j < hi; j += WG) {
            vote_into(side, yq[j] - yi, tq[j] - ti, sparse);
        }
        return;
    }
    for (var c = (lo / CHUNK + lid) * CHUNK; c < hi; c += WG * CHUNK) {
        let end = min(c + CHUNK, params.n_photons);
        let b = bounds[c / CHUNK];
        // The range's partners lie at most `half` away.
        let dt = min(max(abs(b.x - ti), abs(b.y - ti)), i32(params.half));
        let band = bands[dt];
        let whole = lo <= c && end <= hi;
        // The first photon of the chunk at or above the band's lower edge.
        var l = c;
        var h = end;
        while (l < h) {
            let m = (l + h) / 2u;
            if (chunked[m].x < yi - band) {
                l = m + 1u;
            } else {
                h = m;
            }
        }
        for (var j = l; j < end; j++) {
            let p = chunked[j];
            if (p.x > yi + band) {
                break;
            }
            if (whole || (u32(p.z) >= lo && u32(p.z) < hi)) {
                vote_into(side, p.x - yi, p.y - ti, sparse);
            }
        }
    }
}

// The anchor's votes into the (zero) histogram, and the anchor's shared state reset.
fn accumulate(a: u32, lid: u32, sparse: bool) {
    if (lid == 0u) {
        atomicStore(&n_touched, 0u);
        atomicStore(&side_max[0], 0u);
        atomicStore(&side_max[1], 0u);
        atomicStore(&best_score, 0u);
        atomicStore(&best_rank, 0xffffffffu);
    }
    workgroupBarrier();
    let i = anchors[a];
    let r = part[a];
    vote_side(0u, r.x, r.y, tq[i], yq[i], lid, sparse);
    vote_side(1u, r.z, r.w, tq[i], yq[i], lid, sparse);
    workgroupBarrier();
}

// Zeroes the first `n` entries of the histogram.
fn clear(n: u32, lid: u32) {
    for (var b = lid; b < n; b += WG) {
        atomicStore(&hist[b], 0u);
    }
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

// Candidate offset order o is curvature offset c = 0, -1, 1, -2, 2, ...
fn offset(o: u32) -> i32 {
    return select(i32(o / 2u), -i32((o + 1u) / 2u), o % 2u == 1u);
}

fn better(s: u32, r: u32, bs: u32, br: u32) -> bool {
    return s > bs || (s == bs && r < br);
}

// The peak of the anchor's votes: this invocation's best (score, rank) among its candidates.
// The triangle sums are built a tile of bins at a time into workgroup memory, which the scan
// reads: two sums a candidate, not six counts. Dense, the whole tile is written from the histogram,
// one load a bin, and zeroed after. Sparse, the tile is zero but for the sums next to a touched
// bin, which its votes add in (h to tri(m - 1) and tri(m + 1), 2h to tri(m)) and take out after:
// an anchor costs its touched bins, not its bins. Each side's largest sum, an upper bound on
// either side's share of a score, is found first: one tile finds it while it is built.
fn peak(sparse: bool, n_touched: u32, lid: u32) -> vec2<u32> {
    let nb = params.n_bins;
    let mc = params.max_curv;
    let tiles = (nb + TILE - 1u) / TILE;
    let near = 3u * n_touched;
    if (sparse) {
        // The touched bin's neighbours' sums from the five bins about it.
        var top = vec2<u32>(0u, 0u);
        for (var e = lid; e < n_touched; e += WG) {
            let tb = touched[e];
            let side = tb >> 16u;
            let b = i32(tb & 0xffffu);
            let h0 = at(side, b - 2);
            let h1 = at(side, b - 1);
            let h2 = at(side, b);
            let h3 = at(side, b + 1);
            let h4 = at(side, b + 2);
            let sums = max(h0 + 2u * h1 + h2, max(h1 + 2u * h2 + h3, h2 + 2u * h3 + h4));
            top[side] = max(top[side], sums);
        }
        atomicMax(&side_max[0], top.x);
        atomicMax(&side_max[1], top.y);
    } else if (tiles > 1u) {
        for (var side = 0u; side < 2u; side++) {
            var top = 0u;
            for (var m = lid; m < nb + 2u; m += WG) {
                top = max(top, tri(side, i32(m) - 1));
            }
            atomicMax(&side_max[side], top);
        }
    }
    var best = vec2<u32>(0u, 0u);
    for (var t = 0u; t < tiles; t++) {
        // Row `side` holds tri(side, m) for m in k0 - mc .. k0 + width + mc.
        let k0 = t * TILE;
        let width = min(TILE, nb - k0);
        let len = width + 2u * mc;
        let first = i32(k0) - i32(mc);
        if (sparse) {
            for (var e = lid; e < n_touched; e += WG) {
                let tb = touched[e];
                let side = tb >> 16u;
                let b = i32(tb & 0xffffu);
                let h = at(side, b);
                for (var d = -1; d <= 1; d++) {
                    let i = b + d - first;
                    if (i >= 0 && i < i32(len)) {
                        atomicAdd(&tile[side * TILE_ROW + u32(i)], select(h, 2u * h, d == 0));
                    }
                }
            }
        } else {
            // Each invocation a run of the row, sliding along it: one load a bin, not three.
            let run = (len + WG - 1u) / WG;
            let i0 = min(lid * run, len);
            let i1 = min(i0 + run, len);
            for (var side = 0u; side < 2u; side++) {
                var top = 0u;
                var before = at(side, first + i32(i0) - 1);
                var here = at(side, first + i32(i0));
                for (var i = i0; i < i1; i++) {
                    let after = at(side, first + i32(i) + 1);
                    let v = before + 2u * here + after;
                    atomicStore(&tile[side * TILE_ROW + i], v);
                    top = max(top, v);
                    before = here;
                    here = after;
                }
                if (tiles == 1u) {
                    atomicMax(&side_max[side], top);
                }
            }
        }
        workgroupBarrier();
        let bound = atomicLoad(&side_max[0]) + atomicLoad(&side_max[1]);
        // Each entry fixes one bin of one side, read once: every offset pairs it with the
        // other side's bin 2c away (bin k reads tri(0, k - c) and tri(1, k + c)). Dense: every
        // bin of side 0. Sparse: the bins next to a touched one of either side (the rest score
        // zero).
        let n = select(0u, select(len, near, sparse), bound >= params.floor);
        for (var e = lid; e < n; e += WG) {
            // The fixed side and the bin's index in its row.
            var f = 0u;
            var i = i32(e);
            if (sparse) {
                let tb = touched[e / 3u];
                f = tb >> 16u;
                i = i32((tb & 0xffffu) + e % 3u) - 1 - first;
            }
            if (i < 0 || i >= i32(len)) {
                continue;
            }
            let fixed = atomicLoad(&tile[f * TILE_ROW + u32(i)]);
            let sign = select(1, -1, f == 1u);
            for (var o = 0u; o <= 2u * mc; o++) {
                let c = offset(o) * sign;
                let k = i - i32(mc) + c;
                if (k >= 0 && k < i32(width)) {
                    let s = fixed + atomicLoad(&tile[(1u - f) * TILE_ROW + u32(i + 2 * c)]);
                    let rank = o * nb + k0 + u32(k);
                    if (better(s, rank, best.x, best.y)) {
                        best = vec2<u32>(s, rank);
                    }
                }
            }
        }
        // Every invocation's reads of this tile before it is zeroed.
        workgroupBarrier();
        if (sparse) {
            for (var e = lid; e < n_touched; e += WG) {
                let tb = touched[e];
                let side = tb >> 16u;
                for (var d = -1; d <= 1; d++) {
                    let i = i32(tb & 0xffffu) + d - first;
                    if (i >= 0 && i < i32(len)) {
                        atomicStore(&tile[side * TILE_ROW + u32(i)], 0u);
                    }
                }
            }
        } else {
            for (var i = lid; i < 2u * TILE_ROW; i += WG) {
                atomicStore(&tile[i], 0u);
            }
        }
        // The tile zero before the next is written.
        workgroupBarrier();
    }
    return best;
}

@compute @workgroup_size(WG)
fn vote(@builtin(workgroup_id) wid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>, @builtin(local_invocation_id) lid3: vec3<u32>) {
    let lid = lid3.x;
    let nb = params.n_bins;
    for (var a = wid.x; a < params.n_anchors; a += nwg.x) {
        let r = part[a];
        let sparse = SPARSE * (r.y - r.x + r.w - r.z) < nb;
        accumulate(a, lid, sparse);
        // Read before the barriers below: past them the next anchor may reset it.
        let nt = atomicLoad(&n_touched);
        let best = peak(sparse, nt, lid);
        // The best score over the invocations, then the smallest rank among those reaching it.
        atomicMax(&best_score, best.x);
        workgroupBarrier();
        if (best.x == atomicLoad(&best_score)) {
            atomicMin(&best_rank, best.y);
        }
        workgroupBarrier();
        if (lid == 0u) {
            let s = atomicLoad(&best_score);
            let kept = s >= params.floor;
            result[2u * a] = select(0u, s, kept);
            result[2u * a + 1u] = select(0u, atomicLoad(&best_rank), kept);
        }
        // Zero again for the next anchor: the touched bins, or all.
        if (sparse) {
            for (var e = lid; e < nt; e += WG) {
                let t = touched[e];
                atomicStore(&hist[(t >> 16u) * nb + (t & 0xffffu)], 0u);
            }
        } else {
            clear(2u * nb, lid);
        }
    }
}

@compute @workgroup_size(WG)
fn histograms(@builtin(workgroup_id) wid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>, @builtin(local_invocation_id) lid3: vec3<u32>) {
    let lid = lid3.x;
    let nb = params.n_bins;
    for (var a = wid.x; a < params.n_anchors; a += nwg.x) {
        accumulate(a, lid, false);
        for (var b = lid; b < 2u * nb; b += WG) {
            result[a * 2u * nb + b] = atomicLoad(&hist[b]);
        }
        workgroupBarrier();
        clear(2u * nb, lid);
    }
}
