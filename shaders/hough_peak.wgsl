// The strongest cell of the Hough accumulator, as `src/baselines/hough/spec.rs` defines it: the
// largest count, the lowest index on ties. Workgroup g's lanes stride over the cells from
// g * 256 + lane by 256 * (workgroups), then reduce in workgroup memory; each workgroup writes
// its winner (count, index), and the host takes the best of those few: the accumulator itself
// never leaves the device.

// x: the accumulator's cells (a uniform is 16 bytes at least).
@group(0) @binding(0) var<uniform> cells: vec4<u32>;
@group(0) @binding(1) var<storage, read> acc: array<u32>;
@group(0) @binding(2) var<storage, read_write> best: array<u32>;

const LANES: u32 = 256u;
// No cell: a lane or workgroup that visited none.
const NONE: u32 = 0xffffffffu;

var<workgroup> count: array<u32, LANES>;
var<workgroup> index: array<u32, LANES>;

@compute @workgroup_size(256)
fn peak(
    @builtin(local_invocation_index) lane: u32,
    @builtin(workgroup_id) wg: vec3<u32>,
    @builtin(num_workgroups) groups: vec3<u32>,
) {
    var c = 0u;
    var at = NONE;
    // Cells in increasing order: only a larger count replaces, so ties keep the lowest index.
    for (var k = wg.x * LANES + lane; k < cells.x; k += LANES * groups.x) {
        let v = acc[k];
        if (v > c || at == NONE) {
            c = v;
            at = k;
        }
    }
    count[lane] = c;
    index[lane] = at;
    workgroupBarrier();
    for (var s = LANES / 2u; s > 0u; s >>= 1u) {
        if (lane < s) {
            let c1 = count[lane];
            let i1 = index[lane];
            let c2 = count[lane + s];
            let i2 = index[lane + s];
            // A lane that visited no cell (NONE) loses to any that did.
            if (i1 == NONE || (i2 != NONE && (c2 > c1 || (c2 == c1 && i2 < i1)))) {
                count[lane] = c2;
                index[lane] = i2;
            }
        }
        workgroupBarrier();
    }
    if (lane == 0u) {
        best[2u * wg.x] = count[0];
        best[2u * wg.x + 1u] = index[0];
    }
}
