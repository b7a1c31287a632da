#version 330 core
// Fragment stage of the morph program: two-sided Lambert from one light fixed to the camera,
// plus ambient and a little Blinn-Phong specular. Two-sided because the merged mesh is only
// guaranteed consistently oriented, not outward: a normal facing away from the viewer is flipped.

in vec3 eye_position;
in vec3 eye_normal;

uniform vec3 base_colour;  // surface albedo, linear 0..1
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
  vec3 c = base_colour * (ambient + diffuse * lambert) + vec3(specular * highlight);
  frag_colour = vec4(min(c, vec3(1.0)), 1.0);
}
