// The cpu's horizon estimator (src/cpu/horizon.rs, src/cpu/sky.rs, src/cpu/sky_table.rs)
// in GLSL: the horizon walk over the max-mip pyramid, the sectors' closed-form share
// of the sky (or, under an image sky, their tabulated moments), and the SplitMix64
// hashes of the lattice's rotations and strata, on 32-bit words. Included after
// horizon_push.glsl by both horizon shaders, which share one descriptor set.

// World heights, row-major (row j = z index), (cells_x + 1)·(cells_z + 1).
layout(set = 0, binding = 0) readonly buffer Heights { float heights[]; };
// Every max-mip level's maxima, level 0 first.
layout(set = 0, binding = 1) readonly buffer Maxima { float maxima[]; };
// Each level's (offset into maxima, nodes along x).
layout(set = 0, binding = 2) readonly buffer Levels { uvec2 levels[]; };
// Each rotation's sectors' (cos φ, sin φ), rotation r at r·n .. (r + 1)·n.
layout(set = 0, binding = 3) readonly buffer Sectors { vec2 sectors[]; };
// Lattice points: the ray origin (xyz) and the rotation (w, a whole number).
layout(set = 0, binding = 4) readonly buffer Lattice { vec4 lattice[]; };
// The band's horizons: the slope tan γ of band lattice row b, point a, sector j at
// (b·lw + a)·n + j.
layout(set = 0, binding = 5) buffer Gammas { float gammas[]; };
// Under an image sky: rotation r's sector j's moments at node k, 6 floats
// ((r·n + j)·(E + 1) + k)·6 + m·3 + channel, m = 0 (a) and 1 (b).
layout(set = 0, binding = 6) readonly buffer Moments { float moments[]; };

const float PI = 3.14159265358979;
const float HALF_PI = 1.57079632679490;
float inf_() {
    return uintBitsToFloat(0x7f800000u);
}
#define INF inf_()

float height(uint i, uint j) {
    return heights[j * (pc.cells_x + 1u) + i];
}

float node_max(uint level, uint i, uint j) {
    uvec2 l = levels[level];
    return maxima[l.x + j * l.y + i];
}

// The steepest slope (h − y₀)/t over the walk's stretch [t_in, t_out] through cell
// (i, j): at its ends and where it crosses the cell's diagonal.
float cell_slope(int i, int j, vec4 ray, float y0, float t_in, float t_out) {
    uint ui = uint(i), uj = uint(j);
    float h00 = height(ui, uj), h10 = height(ui + 1u, uj);
    float h01 = height(ui, uj + 1u), h11 = height(ui + 1u, uj + 1u);
    float tiny = 1e-6 * (pc.dx + pc.dz);
    float best = -INF;
    float ts[3] = float[3](t_in, t_out, -1.0);
    // fx − fz = 0 on the diagonal.
    float d0 = (ray.x - float(i)) - (ray.y - float(j));
    float dr = ray.z - ray.w;
    if (dr != 0.0) {
        float td = -d0 / dr;
        if (td > t_in && td < t_out) {
            ts[2] = td;
        }
    }
    for (int k = 0; k < 3; k++) {
        float t = ts[k];
        if (!(t > tiny)) {
            continue;
        }
        precise float fx = clamp(ray.x + ray.z * t - float(i), 0.0, 1.0);
        precise float fz = clamp(ray.y + ray.w * t - float(j), 0.0, 1.0);
        precise float h = fx >= fz ? h00 + fx * (h10 - h00) + fz * (h11 - h10)
                                   : h00 + fz * (h01 - h00) + fx * (h11 - h01);
        best = max(best, (h - y0) / t);
    }
    return best;
}

// The horizon's slope tan γ (≥ 0) from `o` along (c, s) in x, z: the walk of
// src/cpu/horizon.rs, which skips every node that cannot rise above the best slope.
float horizon_slope(vec3 o, float c, float s) {
    float ox = o.x * pc.inv_dx, oz = o.z * pc.inv_dz;
    float rx = c * pc.inv_dx, rz = s * pc.inv_dz;
    int cx = int(pc.cells_x), cz = int(pc.cells_z);
    if (!(ox >= 0.0 && oz >= 0.0 && ox <= float(cx) && oz <= float(cz))) {
        return 0.0;
    }
    float inv_x = rx != 0.0 ? 1.0 / rx : 0.0;
    float inv_z = rz != 0.0 ? 1.0 / rz : 0.0;
    uint top = pc.levels - 1u;
    float rise_max = node_max(top, 0u, 0u) - o.y;
    float best = 0.0;
    int i0 = min(int(ox), cx - 1);
    int j0 = min(int(oz), cz - 1);
    float t = 0.0;
    int level = 0;
    for (;;) {
        if (rise_max <= best * t) {
            break;
        }
        int ni = i0 >> level, nj = j0 >> level;
        int x0 = ni << level, x1 = min((ni + 1) << level, cx);
        int z0 = nj << level, z1 = min((nj + 1) << level, cz);
        float tx = rx > 0.0 ? (float(x1) - ox) * inv_x : (rx < 0.0 ? (float(x0) - ox) * inv_x : INF);
        float tz = rz > 0.0 ? (float(z1) - oz) * inv_z : (rz < 0.0 ? (float(z0) - oz) * inv_z : INF);
        float t_exit = max(min(tx, tz), t);
        float rise = node_max(uint(level), uint(ni), uint(nj)) - o.y;
        if (rise > best * t) {
            if (level > 0) {
                level -= 1;
                continue;
            }
            best = max(best, cell_slope(i0, j0, vec4(ox, oz, rx, rz), o.y, t, t_exit));
        }
        if (isinf(t_exit)) {
            break;
        }
        if (tx <= tz) {
            i0 = rx > 0.0 ? x1 : x0 - 1;
            j0 = clamp(int(oz + rz * t_exit), z0, z1 - 1);
        } else {
            j0 = rz > 0.0 ? z1 : z0 - 1;
            i0 = clamp(int(ox + rx * t_exit), x0, x1 - 1);
        }
        if (i0 < 0 || j0 < 0 || i0 >= cx || j0 >= cz) {
            break;
        }
        t = t_exit;
        level = min(level + 1, int(top));
    }
    return best;
}

// The horizon's elevation γ (radians, ≥ 0).
float horizon(vec3 o, float c, float s) {
    return atan(horizon_slope(o, c, s));
}

// max(γ, 0, the elevation of the tangent plane of normal `nrm` in azimuth (c, s)).
float tangent_floor(vec3 nrm, float a, float gamma) {
    float lo = max(gamma, 0.0);
    return a < 0.0 ? max(lo, atan(-a, nrm.y)) : lo;
}

float moment(uint r, uint j, uint m, uint ch, float theta) {
    uint base = (r * pc.n + j) * (pc.elev + 1u);
    float x = clamp(theta / HALF_PI, 0.0, 1.0) * float(pc.elev);
    uint k = min(uint(x), pc.elev - 1u);
    float t = x - float(k);
    float lo = moments[(base + k) * 6u + m * 3u + ch];
    float hi = moments[(base + k + 1u) * 6u + m * 3u + ch];
    return lo * (1.0 - t) + hi * t;
}

// Sector j of rotation r's share of the sky's light for normal `nrm` under horizon
// `gamma`: the closed form of src/cpu/horizon.rs's `sector` (or its sky-view factor,
// or under an image sky its moments), per channel.
vec3 sector_light(vec3 nrm, uint r, uint j, float gamma) {
    vec2 cs = sectors[r * pc.n + j];
    float a = nrm.x * cs.x + nrm.z * cs.y;
    float b = nrm.y;
    float lo = tangent_floor(nrm, a, gamma);
    if ((pc.flags & 1u) != 0u) {
        return vec3((1.0 - min(sin(lo), 1.0)) / float(pc.n));
    }
    float hi = HALF_PI;
    if (b < 0.0) {
        if (a <= 0.0) {
            return vec3(0.0);
        }
        hi = atan(a, -b);
    }
    if (!(lo < hi)) {
        return vec3(0.0);
    }
    if ((pc.flags & 2u) != 0u) {
        vec3 e;
        for (uint ch = 0u; ch < 3u; ch++) {
            e[ch] = a * (moment(r, j, 0u, ch, lo) - moment(r, j, 0u, ch, hi))
                + b * (moment(r, j, 1u, ch, lo) - moment(r, j, 1u, ch, hi));
        }
        return e;
    }
    // The antiderivative a·(θ/2 + sin 2θ/4) + b·sin²θ/2; at the zenith a·π/4 + b/2.
    float sl = sin(lo), cl = cos(lo);
    float fl = a * (lo / 2.0 + sl * cl / 2.0) + b * sl * sl / 2.0;
    float fh = a * HALF_PI / 2.0 + b / 2.0;
    if (hi < HALF_PI) {
        float sh = sin(hi), ch = cos(hi);
        fh = a * (hi / 2.0 + sh * ch / 2.0) + b * sh * sh / 2.0;
    }
    return vec3((fh - fl) * 2.0 / float(pc.n));
}

// Sector j of rotation r's light for normal `nrm` from the elevation `lo` up, the
// tangent plane not counted: linear in (a, b) = (N's horizontal part along the
// sector, N_y), so its sum over the sectors is a dot product with per-point sums
// (horizon_sums.comp). Per channel: (coefficient of a, of b), and w a constant (the
// sky-view factor's).
void open_terms(uint r, uint j, float lo, out vec3 ca, out vec3 cb, out float w) {
    ca = vec3(0.0);
    cb = vec3(0.0);
    w = 0.0;
    if ((pc.flags & 1u) != 0u) {
        w = (1.0 - min(sin(lo), 1.0)) / float(pc.n);
        return;
    }
    if ((pc.flags & 2u) != 0u) {
        for (uint ch = 0u; ch < 3u; ch++) {
            // The moments are summed to the zenith, where they are 0.
            ca[ch] = moment(r, j, 0u, ch, lo);
            cb[ch] = moment(r, j, 1u, ch, lo);
        }
        return;
    }
    // (f(π/2) − f(lo))·2/n of the antiderivative a·(θ/2 + sin 2θ/4) + b·sin²θ/2.
    float sl = sin(lo), cl = cos(lo);
    ca = vec3((HALF_PI / 2.0 - lo / 2.0 - sl * cl / 2.0) * 2.0 / float(pc.n));
    cb = vec3(cl * cl / 2.0 * 2.0 / float(pc.n));
}

// 64-bit words as (low, high) 32-bit halves, for SplitMix64.
uvec2 mul64(uvec2 a, uvec2 b) {
    uint hi, lo;
    umulExtended(a.x, b.x, hi, lo);
    return uvec2(lo, hi + a.x * b.y + a.y * b.x);
}

uvec2 shr64(uvec2 a, uint s) {
    return uvec2((a.x >> s) | (a.y << (32u - s)), a.y >> s);
}

// SplitMix64's finaliser of seed ^ u·K₁ ^ v·K₂ (src/cpu/mod.rs's hash_angle,
// src/cpu/adaptive.rs's stratum_jitter).
uvec2 mix64(uvec2 seed, uint u, uint v) {
    uvec2 z = seed ^ mul64(uvec2(u, 0u), uvec2(0x7F4A7C15u, 0x9E3779B9u))
        ^ mul64(uvec2(v, 0u), uvec2(0x27D4EB4Fu, 0xC2B2AE3Du));
    z = mul64(z ^ shr64(z, 30u), uvec2(0x1CE4E5B9u, 0xBF58476Du));
    z = mul64(z ^ shr64(z, 27u), uvec2(0x133111EBu, 0x94D049BBu));
    return z ^ shr64(z, 31u);
}

// The band's coarse cells, row-major: W·C_x a row, (lumel rows)·C_z rows. Each one's
// light sum (rgb; 0 for a refined cell, whose strata hold it) and area weight (w) ...
layout(set = 0, binding = 7) buffer CellLight { vec4 cell_light[]; };
// ... and its place in the list of refined cells (0xFFFFFFFF: not refined).
layout(set = 0, binding = 8) buffer CellRefined { uint cell_refined[]; };
// The refined cells (band cell indices), and how many (appended by horizon_cells.comp).
layout(set = 0, binding = 9) buffer Refined { uint refined[]; };
layout(set = 0, binding = 10) buffer RefinedCount { uint refined_count; };
// One round's refined walks: γ of round cell c, stratum k, sector j at (c·F² + k)·n + j.
layout(set = 0, binding = 11) buffer StratumGammas { float stratum_gammas[]; };
// Every refined stratum's light times its area weight, at refined index · F² + k.
layout(set = 0, binding = 12) buffer StratumLight { vec4 stratum_light[]; };
// The light planes the counts accumulate into.
layout(set = 0, binding = 13) buffer LightR { float light_r[]; };
layout(set = 0, binding = 14) buffer LightG { float light_g[]; };
layout(set = 0, binding = 15) buffer LightB { float light_b[]; };
// Each band lattice point's sums of its sectors' open terms (open_terms), per channel
// (x: Σ cos φ·a-coefficient, y: Σ sin φ·a-coefficient, z: Σ b-coefficient, w: Σ
// constant) at point·3 + channel: its light for a normal N is N.x·x + N.z·y + N.y·z + w
// less the sectors its tangent plane rises above the horizon in.
layout(set = 0, binding = 16) buffer PointSums { vec4 point_sums[]; };

// Workgroups are spread over x and y (at most 65 535 along each).
uint invocation() {
    return (gl_WorkGroupID.y * gl_NumWorkGroups.x + gl_WorkGroupID.x) * gl_WorkGroupSize.x
        + gl_LocalInvocationID.x;
}

struct Piece {
    vec3 position;
    vec3 normal;
    float weight;
};

// Stratum (fa, fb) of coarse cell (ca, cb) of lumel (u, v): its jittered point on the
// surface (src/cpu/adaptive.rs's Layout::strata, one piece a stratum).
Piece stratum(uint u, uint v, uint ca, uint cb, uint fa, uint fb) {
    uvec2 h = mix64(uvec2(0u), (u * pc.cx + ca) * pc.f + fa, (v * pc.cz + cb) * pc.f + fb);
    float jx = float(h.x & 0xFFFFFFu) / 16777216.0;
    float jz = float(h.y & 0xFFFFFFu) / 16777216.0;
    float f = float(pc.f);
    precise float x = (float(u) + (float(ca) + (float(fa) + jx) / f) / float(pc.cx)) * pc.su;
    precise float z = (float(v) + (float(cb) + (float(fb) + jz) / f) / float(pc.cz)) * pc.sv;
    x = clamp(x, 0.0, float(pc.cells_x) * pc.dx);
    z = clamp(z, 0.0, float(pc.cells_z) * pc.dz);
    uint i = min(uint(x * pc.inv_dx), pc.cells_x - 1u);
    uint j = min(uint(z * pc.inv_dz), pc.cells_z - 1u);
    float fx = x * pc.inv_dx - float(i);
    float fz = z * pc.inv_dz - float(j);
    float h00 = height(i, j), h10 = height(i + 1u, j);
    float h01 = height(i, j + 1u), h11 = height(i + 1u, j + 1u);
    float gx, gz;
    if (fz < fx) {
        gx = (h10 - h00) * pc.inv_dx;
        gz = (h11 - h10) * pc.inv_dz;
    } else {
        gx = (h11 - h01) * pc.inv_dx;
        gz = (h01 - h00) * pc.inv_dz;
    }
    precise float y = h00 + gx * (x - float(i) * pc.dx) + gz * (z - float(j) * pc.dz);
    Piece p;
    p.position = vec3(x, y, z);
    p.normal = normalize(vec3(-gx, 1.0, -gz));
    p.weight = 1.0 / p.normal.y;
    return p;
}

// Band cell `cell`'s lumel (u, v, v in the whole lightmap) and coarse cell (ca, cb).
uvec4 cell_place(uint cell) {
    uint per_row = pc.width * pc.cx;
    uint row = cell / per_row;
    uint col = cell % per_row;
    return uvec4(col / pc.cx, pc.lumel_row0 + row / pc.cz, col % pc.cx, row % pc.cz);
}

// Refined stratum k of band cell `cell`: its rotation, hash_angle(0x05eed5e7,
// a0 << 12 | k, g) for the cell's lattice corner (a0, g) (src/cpu/adaptive.rs).
uint stratum_rotation(uvec4 c, uint k) {
    uint a0 = c.x * pc.cx + c.z;
    uint g = c.y * pc.cz + c.w;
    return mix64(uvec2(0x05EED5E7u, 0u), (a0 << 12u) | k, g).y >> 28u;
}
