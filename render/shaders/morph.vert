#version 330 core
// Vertex stage of the morph program, shared by every frame: both shapes' positions and normals are
// attributes of the same vertex (the overlay gives A and B identical vertex order), and one uniform
// t in [0, 1] blends them here, so a frame costs one uniform update and no vertex upload.

in vec3 pos_a;  // position on shape A (t = 0)
in vec3 pos_b;  // position on shape B (t = 1)
in vec3 nrm_a;  // unit vertex normal of A
in vec3 nrm_b;  // unit vertex normal of B

uniform float t;          // morph parameter
uniform mat4 view;        // world -> eye, rigid (rotation + translation)
uniform mat4 projection;  // eye -> clip

out vec3 eye_position;
out vec3 eye_normal;

void main() {
  vec4 p = view * vec4(mix(pos_a, pos_b, t), 1.0);
  eye_position = p.xyz;
  // view is rigid, so its upper 3x3 is its own inverse transpose and maps normals as well. The
  // blended normal is not unit length; the fragment stage normalises after interpolation anyway.
  eye_normal = mat3(view) * mix(nrm_a, nrm_b, t);
  gl_Position = projection * p;
}
