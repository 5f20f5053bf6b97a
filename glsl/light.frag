#version 450
// Writes the index of the lumel under the fragment (v·W + u + 1), read from the index
// texture through a NEAREST sampler: the 2007 index colours, with 32 bits.

layout(set = 0, binding = 0) uniform usampler2D lumel_index;

layout(location = 0) in vec2 lightmap_uv;
layout(location = 0) out uint out_index;

void main() {
    out_index = texture(lumel_index, lightmap_uv).r;
}
