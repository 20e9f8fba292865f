// Shared by every hymesh kernel: prepended to each kernel's source before compilation.
// Keep in sync with src/kernels/mod.rs and src/lattice.rs (the CPU twins).

// One octree cell of the level being processed. Keep in sync with `CellGeom` (32 bytes).
struct Cell {
    ox: i32,
    oy: i32,
    oz: i32,
    h: u32,
    start: u32,
    len: u32,
    pad0: u32,
    pad1: u32,
}

const FRAC_BITS: u32 = 8u;
const FRAC_ONE: i32 = 256;

// Local coordinate of lattice offset `o` (0 <= o < 2^h) in 1/256ths (`frac8`).
fn frac8(o: i32, h: u32) -> i32 {
    if (h >= FRAC_BITS) {
        return o >> (h - FRAC_BITS);
    }
    return o << (FRAC_BITS - h);
}

fn local_coords(p: vec3<i32>, c: Cell) -> vec3<i32> {
    return vec3<i32>(frac8(p.x - c.ox, c.h), frac8(p.y - c.oy, c.h), frac8(p.z - c.oz, c.h));
}

// `a + (b - a) * u / 256`, rounded (`lerp`).
fn lerp_i(a: i32, b: i32, u: i32) -> i32 {
    return a + (((b - a) * u + (FRAC_ONE / 2)) >> FRAC_BITS);
}

// The integer predicate of the guarantee (`within`): |p - o|^2 <= r2 in lattice units.
fn within(p: vec3<i32>, o: vec3<i32>, r2: u32) -> bool {
    let d = p - o;
    if (any(d > vec3<i32>(32767)) || any(d < vec3<i32>(-32767))) {
        return false;
    }
    let s = u32(d.x * d.x) + u32(d.y * d.y) + u32(d.z * d.z);
    return s <= r2;
}

