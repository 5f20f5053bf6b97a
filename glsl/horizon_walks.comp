#version 450
// The refined cells' own horizons, one round of them (refined cells chunk ..
// chunk + chunk_cells): one invocation a cell, stratum and sector walks from the
// stratum's origin in the stratum's rotation (src/cpu/adaptive.rs's cell_share).

layout(local_size_x = 64) in;

#include "horizon_push.glsl"
#include "horizon.glsl"

void main() {
    uint id = invocation();
    uint strata = pc.f * pc.f;
    if (id >= pc.chunk_cells * strata * pc.n) {
        return;
    }
    uint j = id % pc.n;
    uint k = (id / pc.n) % strata;
    uint cell = refined[pc.chunk + id / (pc.n * strata)];
    uvec4 c = cell_place(cell);
    Piece p = stratum(c.x, c.y, c.z, c.w, k % pc.f, k / pc.f);
    uint r = stratum_rotation(c, k);
    vec2 cs = sectors[r * pc.n + j];
    stratum_gammas[id] = horizon(p.position + p.normal * pc.eps, cs.x, cs.y);
}
