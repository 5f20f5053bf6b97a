#version 450
// One coarse cell of the band a invocation (src/cpu/adaptive.rs's cell_share): per
// distinct normal of its strata, the light its four lattice corners' horizons give;
// where those differ by at most `refine` (relative to `scale`), the light interpolated
// bilinearly to every stratum, summed with the strata's area weights; else the cell
// joins the list of refined cells, whose strata walk their own horizons
// (horizon_walks.comp, horizon_strata.comp).

layout(local_size_x = 64) in;

#include "horizon_push.glsl"
#include "horizon.glsl"

// A coarse cell's strata have at most 8 distinct normals (a cell within one heightmap
// cell has two; one straddling 2×2 cells eight); more, and the cell is refined.
#define MAX_NORMALS 8
// Strata a coarse cell: F ≤ 4 (every quality the Vulkan baker bakes).
#define MAX_STRATA 16

// The light of the sky above the horizons of band lattice point (row b, column a) for
// normal `nrm` (N_y > 0, the terrain's): its sums' dot product, with the sectors where
// the tangent plane rises above the horizon (−a > N_y·tan γ) taken from there up
// instead (src/cpu/horizon.rs's facing_span).
vec3 corner_light(vec3 nrm, uint b, uint a) {
    uint point = b * pc.lw + a;
    uint r = uint(lattice[(pc.lattice_row0 + b) * pc.lw + a].w);
    vec4 nv = vec4(nrm.x, nrm.z, nrm.y, 1.0);
    vec3 e = vec3(dot(nv, point_sums[point * 3u]), dot(nv, point_sums[point * 3u + 1u]),
                  dot(nv, point_sums[point * 3u + 2u]));
    uint base = point * pc.n;
    for (uint j = 0u; j < pc.n; j++) {
        vec2 cs = sectors[r * pc.n + j];
        float aj = nrm.x * cs.x + nrm.z * cs.y;
        float slope = gammas[base + j];
        if (-aj > nrm.y * slope) {
            float lo = atan(slope);
            vec3 ca, cb;
            float w;
            open_terms(r, j, lo, ca, cb, w);
            e += sector_light(nrm, r, j, lo) - (aj * ca + nrm.y * cb + w);
        }
    }
    return e;
}

void main() {
    uint cell = invocation();
    uint cells = pc.width * pc.cx * pc.lumel_rows * pc.cz;
    if (cell >= cells) {
        return;
    }
    uvec4 c = cell_place(cell);
    uint u = c.x, v = c.y, ca = c.z, cb = c.w;
    uint row = (v - pc.lumel_row0) * pc.cz + cb;
    uint a0 = u * pc.cx + ca;
    uint g = v * pc.cz + cb;
    float ox = float(a0) / float(pc.cx) * pc.su;
    float oz = float(g) / float(pc.cz) * pc.sv;
    float side_x = pc.su / float(pc.cx);
    float side_z = pc.sv / float(pc.cz);
    vec3 normals[MAX_NORMALS];
    vec3 at[MAX_NORMALS * 4];
    // Each stratum's normal (an index into `normals`), its place in the cell and its
    // area weight, from one computation of its piece.
    uint which[MAX_STRATA];
    vec2 place[MAX_STRATA];
    float wt[MAX_STRATA];
    uint count = 0u;
    float spread = 0.0;
    float weight = 0.0;
    for (uint k = 0u; k < pc.f * pc.f; k++) {
        Piece p = stratum(u, v, ca, cb, k % pc.f, k / pc.f);
        weight += p.weight;
        wt[k] = p.weight;
        place[k] = vec2(clamp((p.position.x - ox) / side_x, 0.0, 1.0),
                        clamp((p.position.z - oz) / side_z, 0.0, 1.0));
        uint q = 0u;
        while (q < count && !all(equal(normals[q], p.normal))) {
            q++;
        }
        which[k] = q;
        if (q < count) {
            continue;
        }
        if (count == MAX_NORMALS) {
            spread = INF;
            continue;
        }
        normals[count] = p.normal;
        vec3 c0 = corner_light(p.normal, row, a0);
        vec3 c1 = corner_light(p.normal, row, a0 + 1u);
        vec3 c2 = corner_light(p.normal, row + 1u, a0);
        vec3 c3 = corner_light(p.normal, row + 1u, a0 + 1u);
        at[count * 4u] = c0;
        at[count * 4u + 1u] = c1;
        at[count * 4u + 2u] = c2;
        at[count * 4u + 3u] = c3;
        vec3 d = (max(max(c0, c1), max(c2, c3)) - min(min(c0, c1), min(c2, c3))) * pc.scale.rgb;
        spread = max(spread, max(d.r, max(d.g, d.b)));
        count += 1u;
    }
    if (spread > pc.refine) {
        uint at_list = atomicAdd(refined_count, 1u);
        refined[at_list] = cell;
        cell_refined[cell] = at_list;
        cell_light[cell] = vec4(0.0, 0.0, 0.0, weight);
        return;
    }
    vec3 sum = vec3(0.0);
    for (uint k = 0u; k < pc.f * pc.f; k++) {
        uint q = which[k] * 4u;
        vec2 fr = place[k];
        vec3 top = at[q] + (at[q + 1u] - at[q]) * fr.x;
        vec3 bottom = at[q + 2u] + (at[q + 3u] - at[q + 2u]) * fr.x;
        sum += (top + (bottom - top) * fr.y) * wt[k];
    }
    cell_refined[cell] = 0xFFFFFFFFu;
    cell_light[cell] = vec4(sum, weight);
}
