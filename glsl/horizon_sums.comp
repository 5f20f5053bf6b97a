#version 450
// Each band lattice point's sums of its sectors' open terms (glsl/include/horizon.glsl's
// open_terms, above the horizon γ): the light of the sky above its horizons for any
// normal is then one dot product a channel, less the few sectors where the normal's
// tangent plane rises above γ (horizon_cells.comp's corner_light).

layout(local_size_x = 64) in;

#include "horizon_push.glsl"
#include "horizon.glsl"

void main() {
    uint point = invocation();
    if (point >= (pc.lumel_rows * pc.cz + 1u) * pc.lw) {
        return;
    }
    uint r = uint(lattice[pc.lattice_row0 * pc.lw + point].w);
    vec4 sums[3] = vec4[3](vec4(0.0), vec4(0.0), vec4(0.0));
    for (uint j = 0u; j < pc.n; j++) {
        vec2 cs = sectors[r * pc.n + j];
        vec3 ca, cb;
        float w;
        open_terms(r, j, atan(gammas[point * pc.n + j]), ca, cb, w);
        for (uint ch = 0u; ch < 3u; ch++) {
            sums[ch] += vec4(cs.x * ca[ch], cs.y * ca[ch], cb[ch], w);
        }
    }
    for (uint ch = 0u; ch < 3u; ch++) {
        point_sums[point * 3u + ch] = sums[ch];
    }
}
