#version 450
// The horizons of one band of sky-lattice points (src/cpu/adaptive.rs's HorizonField):
// one invocation a point and sector walks the max-mip pyramid from the point's origin
// along its rotation's sector, and keeps the horizon's slope (glsl/include/horizon.glsl). One walk an invocation:
// lavapipe ends every loop of an invocation (of its group of SIMD lanes) once they
// have run 65 535 iterations together (gallivm's loop limiter), so no shader here
// walks more than one horizon.

layout(local_size_x = 64) in;

#include "horizon_push.glsl"
#include "horizon.glsl"

void main() {
    uint id = invocation();
    uint points = (pc.lumel_rows * pc.cz + 1u) * pc.lw;
    if (id >= points * pc.n) {
        return;
    }
    // Neighbouring invocations walk neighbouring points along the same sector: their
    // walks visit the same nodes, so a group of SIMD lanes stays together.
    uint j = id / points;
    uint point = id % points;
    vec4 p = lattice[pc.lattice_row0 * pc.lw + point];
    uint r = uint(p.w);
    vec2 cs = sectors[r * pc.n + j];
    gammas[point * pc.n + j] = horizon_slope(p.xyz, cs.x, cs.y);
}
