// Horizon-sky push constants (glsl/horizons.comp, glsl/horizon_cells.comp); the host's
// `gpu::push::HorizonPush`, 128 bytes.
layout(push_constant) uniform Push {
    uint cells_x;      // heightmap cells along x
    uint cells_z;      // and along z
    uint levels;       // max-mip levels (level 0 = cells; the last has one node)
    uint n;            // sectors
    float inv_dx;      // 1 / cell width
    float inv_dz;      // 1 / cell depth
    float dx;          // cell width
    float dz;          // cell depth
    uint lw;           // lattice points along x: W·C_x + 1
    uint lattice_row0; // the band's first lattice row, counted in the lattice buffer
    uint chunk;        // the first refined cell of this round of refined walks
    uint cx;           // coarse cells along a lumel's x side
    uint cz;           // and along its z side
    uint f;            // strata along a coarse cell's side
    uint width;        // lumels a row
    uint lumel_row0;   // the band's first lumel row (in the whole lightmap)
    uint lumel_rows;   // lumel rows in the band
    uint flags;        // bit 0: the sky-view factor (solid angle) instead of A(p);
                       // bit 1: an image sky (the sectors' moments at binding 6)
    uint chunk_cells;  // refined cells in this round
    uint elev;         // E: the moments' elevation steps
    float su;          // a lumel's side along x
    float sv;          // and along z
    float eps;         // the lift of a ray's origin off the surface
    float refine;      // a cell whose corners' light differs by more walks its strata
    vec4 amb;          // rgb: the sky's colour
    vec4 scale;        // rgb: what a difference of light counts for against `refine`
} pc;
