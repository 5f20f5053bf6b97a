#version 450
// Writes the index of the lumel under the fragment (v·W + u + 1), read from the index
// texture through a NEAREST sampler: the 2007 index colours, with 32 bits.
//
// It also counts every fragment of every lumel, hidden or not (the shader has side
// effects and does not ask for early fragment tests, so it runs before the depth test):
// the depth-tested count over this one is the lumel's visible fraction, and the lumel
// borders' pixel quantisation, the same in both counts, cancels (docs/lumels.md).

layout(set = 0, binding = 0) uniform usampler2D lumel_index;
layout(set = 0, binding = 1) buffer AllCounts { uint all_counts[]; };

layout(location = 0) in vec2 lightmap_uv;
layout(location = 0) out uint out_index;

void main() {
    uint index = texture(lumel_index, lightmap_uv).r;
    out_index = index;
    atomicAdd(all_counts[index - 1u], 1u);
}
