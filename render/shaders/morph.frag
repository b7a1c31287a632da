#version 330 core
// Fragment stage of the morph program: the surface colour mixes A's look and B's by the same t as
// the positions (each look: vertex colour times its texture sample, when it has a texture), lit by
// two-sided Lambert from one light fixed to the camera, plus ambient and a little Blinn-Phong
// specular. Two-sided because the merged mesh is only guaranteed consistently oriented, not
// outward: a normal facing away from the viewer is flipped.

in vec3 eye_position;
in vec3 eye_normal;
in vec4 colour_a;
in vec4 colour_b;
in vec2 tex_a;
in vec2 tex_b;

uniform float t;           // morph parameter
uniform sampler2D image_a; // A's texture (unit 0)
uniform sampler2D image_b; // B's texture (unit 1)
uniform int textured_a;    // 1: A's look is sampled from image_a
uniform int textured_b;
uniform vec3 light_dir;    // unit vector towards the light, eye space
uniform float ambient;     // ambient weight
uniform float diffuse;     // Lambert weight
uniform float specular;    // specular weight (white highlight)
uniform float shininess;   // Blinn-Phong exponent

out vec4 frag_colour;

void main() {
  float len = length(eye_normal);
  // A zero blended normal (opposite normals on A and B) falls back to the light direction.
  vec3 n = len > 1e-12 ? eye_normal / len : light_dir;
  if (!gl_FrontFacing) n = -n;
  vec3 v = normalize(-eye_position);
  float lambert = max(dot(n, light_dir), 0.0);
  float highlight = lambert > 0.0 ? pow(max(dot(n, normalize(light_dir + v)), 0.0), shininess) : 0.0;
  vec3 look_a = colour_a.rgb * (textured_a == 1 ? texture(image_a, tex_a).rgb : vec3(1.0));
  vec3 look_b = colour_b.rgb * (textured_b == 1 ? texture(image_b, tex_b).rgb : vec3(1.0));
  vec3 albedo = mix(look_a, look_b, t);
  vec3 c = albedo * (ambient + diffuse * lambert) + vec3(specular * highlight);
  frag_colour = vec4(min(c, vec3(1.0)), 1.0);
}
