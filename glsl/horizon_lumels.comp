#version 450
// Every lumel of the band: its coarse cells' light (a refined cell's from its strata)
// over their area weight, times the sky's colour, added to the light planes
// (src/cpu/adaptive.rs's HorizonField::add_row).

layout(local_size_x = 64) in;

#include "horizon_push.glsl"
#include "horizon.glsl"

void main() {
    uint id = invocation();
    if (id >= pc.lumel_rows * pc.width) {
        return;
    }
    uint u = id % pc.width;
    uint vb = id / pc.width;
    uint strata = pc.f * pc.f;
    vec3 sum = vec3(0.0);
    float weight = 0.0;
    for (uint cb = 0u; cb < pc.cz; cb++) {
        for (uint ca = 0u; ca < pc.cx; ca++) {
            uint cell = (vb * pc.cz + cb) * pc.width * pc.cx + u * pc.cx + ca;
            vec4 l = cell_light[cell];
            weight += l.w;
            uint at_list = cell_refined[cell];
            if (at_list == 0xFFFFFFFFu) {
                sum += l.rgb;
                continue;
            }
            for (uint k = 0u; k < strata; k++) {
                sum += stratum_light[at_list * strata + k].rgb;
            }
        }
    }
    uint i = (pc.lumel_row0 + vb) * pc.width + u;
    vec3 e = pc.amb.rgb * (sum / weight);
    light_r[i] += e.r;
    light_g[i] += e.g;
    light_b[i] += e.b;
}
