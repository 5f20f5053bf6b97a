#version 450
// The light of every stratum of one round of refined cells from its own horizons
// (horizon_walks.comp), times its area weight.

layout(local_size_x = 64) in;

#include "horizon_push.glsl"
#include "horizon.glsl"

void main() {
    uint id = invocation();
    uint strata = pc.f * pc.f;
    if (id >= pc.chunk_cells * strata) {
        return;
    }
    uint k = id % strata;
    uint at_list = pc.chunk + id / strata;
    uvec4 c = cell_place(refined[at_list]);
    Piece p = stratum(c.x, c.y, c.z, c.w, k % pc.f, k / pc.f);
    uint r = stratum_rotation(c, k);
    vec3 e = vec3(0.0);
    for (uint j = 0u; j < pc.n; j++) {
        e += sector_light(p.normal, r, j, stratum_gammas[id * pc.n + j]);
    }
    stratum_light[at_list * strata + k] = vec4(e * p.weight, 0.0);
}
