#version 450
// Occluders (the terrain's skirts, later meshes): they take part in the depth test
// and write a value above every lumel index, which the counters ignore.

layout(location = 0) out uint out_index;

void main() {
    out_index = 0xFFFFFFFFu;
}
