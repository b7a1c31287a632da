#version 330 core
// Vertex stage of the morph program, shared by every frame: both shapes' positions, normals and
// looks (colour, texture coordinates) are attributes of the same vertex (the overlay gives A and B
// identical vertex order), and one uniform t in [0, 1] blends them, so a frame costs one uniform
// update and no vertex upload. An attribute a surface lacks is a constant (glVertexAttrib).

in vec3 pos_a;  // position on shape A (t = 0)
in vec3 pos_b;  // position on shape B (t = 1)
in vec3 nrm_a;  // unit vertex normal of A
in vec3 nrm_b;  // unit vertex normal of B
in vec4 col_a;  // vertex colour of A (RGBA 0..1)
in vec4 col_b;  // vertex colour of B
in vec2 uv_a;   // texture coordinates on A's image (OBJ convention: v up)
in vec2 uv_b;   // texture coordinates on B's image

uniform float t;          // morph parameter
uniform mat4 view;        // world -> eye, rigid (rotation + translation)
uniform mat4 projection;  // eye -> clip

out vec3 eye_position;
out vec3 eye_normal;
out vec4 colour_a;
out vec4 colour_b;
out vec2 tex_a;
out vec2 tex_b;

void main() {
  vec4 p = view * vec4(mix(pos_a, pos_b, t), 1.0);
  eye_position = p.xyz;
  // view is rigid, so its upper 3x3 is its own inverse transpose and maps normals as well. The
  // blended normal is not unit length; the fragment stage normalises after interpolation anyway.
  eye_normal = mat3(view) * mix(nrm_a, nrm_b, t);
  colour_a = col_a;
  colour_b = col_b;
  // images are uploaded top row first, so image row 0 is texture coordinate 0
  tex_a = vec2(uv_a.x, 1.0 - uv_a.y);
  tex_b = vec2(uv_b.x, 1.0 - uv_b.y);
  gl_Position = projection * p;
}
