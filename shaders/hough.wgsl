// The full parametric Hough accumulator on the GPU: the same integer semantics as
// `src/hough.rs` (see its module doc). Invocation (x, y) = (photon, curvature cell): it walks
// the slope cells and adds one vote to the intercept bin its photon implies in each.

struct Params {
    n_a: u32,
    n_b: u32,
    n_c: u32,
    n_photons: u32,
    a0: i32,
    da: i32,
    b0: i32,
    db: i32,
    c0: i32,
    cw: i32,
    _pad0: u32,
    _pad1: u32,
}

@group(0) @binding(0) var<uniform> params: Params;
@group(0) @binding(1) var<storage, read> u: array<i32>;
@group(0) @binding(2) var<storage, read> y: array<i32>;
@group(0) @binding(3) var<storage, read_write> acc: array<atomic<u32>>;

// Floor division for b > 0 (WGSL's `/` truncates towards zero).
fn floor_div(a: i32, b: i32) -> i32 {
    let q = a / b;
    return select(q, q - 1, (a % b != 0) && (a < 0));
}

// The intercept bin of slope cell `j` for a photon at `up` whose curvature term is taken off.
fn bin(curved: i32, up: i32, j: u32) -> i32 {
    let b = params.b0 + i32(j) * params.db;
    return floor_div(curved - ((b * up) >> 10u) - params.c0, params.cw);
}

// The first slope cell from which `k >= edge` (rising: the bin grows with the slope) or
// `k < edge` (falling) holds, by bisection: `HoughParams::slopes`.
fn first(curved: i32, up: i32, edge: i32, rising: bool) -> u32 {
    var lo = 0u;
    var hi = params.n_b;
    while (lo < hi) {
        let mid = lo + (hi - lo) / 2u;
        let k = bin(curved, up, mid);
        if (select((k < edge), (k >= edge), rising)) {
            hi = mid;
        } else {
            lo = mid + 1u;
        }
    }
    return lo;
}

@compute @workgroup_size(64)
fn accumulate(@builtin(global_invocation_id) gid: vec3<u32>) {
    let p = gid.x;
    let i = gid.y;
    if (p >= params.n_photons || i >= params.n_a) {
        return;
    }
    let up = u[p];
    let a = params.a0 + i32(i) * params.da;
    // `>>` on i32 is arithmetic: floor division by 1024, as in Rust.
    let curved = y[p] - ((((a * up) >> 10u) * up) >> 10u);
    // The bin moves monotonically with the slope, so the slopes that land inside the
    // intercept range are one run (`HoughParams::slopes`).
    let n_c = i32(params.n_c);
    let rising = up < 0;
    let start = first(curved, up, select(n_c, 0, rising), rising);
    let end = first(curved, up, select(0, n_c, rising), rising);
    for (var j = start; j < end; j++) {
        let k = bin(curved, up, j);
        atomicAdd(&acc[(i * params.n_b + j) * params.n_c + u32(k)], 1u);
    }
}
