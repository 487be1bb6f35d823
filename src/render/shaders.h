// The GLSL sources of the renderer's programs (src/render/renderer.cpp links
// them: "#version 330 core" and then the parts named there, in order). Kept
// apart from the renderer so the drawing code reads without 250 lines of
// strings in the way; internal to src/render.
//
// Colours are linear; the shaders encode sRGB at the end (encode_srgb).
#pragma once

namespace sculpt::glsl {

inline constexpr const char* kLighting = R"(
uniform vec3 u_key_dir;    // view space, towards the light
uniform vec3 u_fill_dir;
uniform vec3 u_up_view;    // world +z in view space
// Display encoding: gamma 2 (a square root; close to sRGB and far cheaper than pow).
vec3 encode_srgb(vec3 c) { return sqrt(clamp(c, 0.0, 1.0)); }
// lit: the share of the key and fill lights (and their highlight) that reaches
// the point, 1 unless a tool's shadow falls on it (tool_light, kToolShadow).
vec3 shade(vec3 albedo, vec3 n, vec3 to_eye, float lit) {
  float key = max(dot(n, u_key_dir), 0.0);
  float fill = max(dot(n, u_fill_dir), 0.0);
  float hemi = 0.5 + 0.5 * dot(n, u_up_view);
  vec3 ambient = mix(vec3(0.05, 0.045, 0.04), vec3(0.16, 0.17, 0.20), hemi);
  vec3 h = normalize(u_key_dir + to_eye);
  float s = max(dot(n, h), 0.0);
  float s2 = s * s, s4 = s2 * s2, s8 = s4 * s4, s16 = s8 * s8;
  float spec = s16 * s16 * s16 * (key > 0.0 ? 1.0 : 0.0);  // s^48
  return albedo * (ambient + lit * (0.8 * key + 0.18 * fill)) + vec3(0.25 * lit) * spec;
}
)";

// The tools' shadows on the material and on each other, straight down
// (renderer.cpp draws the map each frame): u_tool_shadow holds, seen from
// above over the ground square, r = the share of the texel under a box's
// underside and g = r times the height of the highest underside there, as
// 0..1 over u_tool_z (the z of 0, the span of 1). A point lower than that
// underside (by more than u_tool_bias, the 8-bit rounding) is in the shadow:
// its direct light is cut to 0.2 when the tool nearly touches it, to 0.5 when
// it is u_tool_fade or more below it, so the shadow's darkness tells the gap.
// The light that falls straight down lights a surface by how much it faces
// up, so that is also how much its shadow takes away: `up` is the normal's
// world z, and a wall under a tool (up = 0) keeps its light instead of
// showing the tool's outline as a dark stripe all the way down.
// Linear filtering makes the outline soft over one texel. With
// TOOL_SHADOWS undefined (no boxes, or shadows off) it costs nothing: llvmpipe
// would run the lookup for every fragment whatever a uniform said.
inline constexpr const char* kToolShadowOn = "#define TOOL_SHADOWS 1\n";
inline constexpr const char* kToolShadow = R"(
#ifdef TOOL_SHADOWS
uniform sampler2D u_tool_shadow;
uniform vec2 u_ground_center;
uniform float u_ground_half;
uniform vec2 u_tool_z;
uniform float u_tool_bias;
uniform float u_tool_fade;
float tool_light(vec3 world, float up) {
  vec4 s = texture(u_tool_shadow, (world.xy - u_ground_center) / (2.0 * u_ground_half) + 0.5);
  float gap = u_tool_z.x + u_tool_z.y * s.g / max(s.r, 0.004) - world.z;
  float cover = gap > u_tool_bias ? s.r * clamp(up, 0.0, 1.0) : 0.0;
  return 1.0 - cover * mix(0.8, 0.5, clamp(gap / u_tool_fade, 0.0, 1.0));
}
#else
float tool_light(vec3 world, float up) { return 1.0; }
#endif
)";

inline constexpr const char* kSphereVs = R"(
layout(location = 0) in vec4 a_sphere;  // centre xyz (world), radius
layout(location = 1) in vec4 a_color;   // rgb albedo, a: marker bits / 255
uniform mat4 u_view;
uniform mat4 u_proj;
out vec3 v_pos;
flat out vec3 v_center;
flat out float v_radius;
flat out vec3 v_color;
flat out float v_fixed;
void main() {
  vec3 c = (u_view * vec4(a_sphere.xyz, 1.0)).xyz;
  float r = a_sphere.w;
  float d = length(c);
  v_center = c;
  v_radius = r;
  v_color = a_color.rgb;
  v_fixed = mod(floor(a_color.a * 255.0 + 0.5), 2.0);
  if (d <= r * 1.001) {  // the eye is inside: draw nothing
    gl_Position = vec4(2.0, 2.0, 2.0, 1.0);
    v_pos = vec3(0.0);
    return;
  }
  // A quad through the centre, perpendicular to the eye ray: the cone that
  // touches the sphere from the eye meets it in a circle of radius r d / sqrt(d^2 - r^2).
  vec3 w = c / d;
  vec3 u = normalize(abs(w.y) < 0.99 ? cross(w, vec3(0.0, 1.0, 0.0)) : cross(w, vec3(1.0, 0.0, 0.0)));
  vec3 v = cross(w, u);
  float half_size = r * d / sqrt(d * d - r * r);
  vec2 corner = vec2((gl_VertexID & 1) != 0 ? 1.0 : -1.0, (gl_VertexID & 2) != 0 ? 1.0 : -1.0);
  vec3 p = c + half_size * (corner.x * u + corner.y * v);
  v_pos = p;
  gl_Position = u_proj * vec4(p, 1.0);
}
)";

inline constexpr const char* kSphereFs = R"(
in vec3 v_pos;
flat in vec3 v_center;
flat in float v_radius;
flat in vec3 v_color;
flat in float v_fixed;
uniform mat4 u_proj;
uniform mat4 u_view_inv;  // view to world
out vec4 o_color;
void main() {
  vec3 dir = normalize(v_pos);
  float b = dot(dir, v_center);
  vec3 q = v_center - b * dir;            // centre to the ray's closest point
  float h = v_radius * v_radius - dot(q, q);
  if (h < 0.0) discard;
  float t = b - sqrt(h);
  vec3 p = t * dir;
  vec3 n = (p - v_center) / v_radius;
  vec3 albedo = v_color;
  if (v_fixed > 0.5) {
    // Fixed objects: darker, with a dark ring at the outline.
    float facing = dot(n, -dir);
    albedo = mix(albedo, vec3(0.05, 0.06, 0.12), facing < 0.55 ? 0.85 : 0.55);
  }
  float lit = tool_light((u_view_inv * vec4(p, 1.0)).xyz, dot(n, u_up_view));
  o_color = vec4(encode_srgb(shade(albedo, n, -dir, lit)), 1.0);
  vec4 clip = u_proj * vec4(p, 1.0);
  gl_FragDepth = 0.5 * (clip.z / clip.w) + 0.5;
}
)";

inline constexpr const char* kTriVs = R"(
layout(location = 0) in vec3 a_pos;
layout(location = 1) in vec3 a_normal;
layout(location = 2) in vec4 a_color;
uniform mat4 u_view;
uniform mat4 u_proj;
out vec3 v_pos;
out vec3 v_world;
out vec3 v_normal;
out vec3 v_color;
void main() {
  vec4 p = u_view * vec4(a_pos, 1.0);
  v_world = a_pos;
  v_pos = p.xyz;
  v_normal = mat3(u_view) * a_normal;
  v_color = a_color.rgb;
  gl_Position = u_proj * p;
}
)";

inline constexpr const char* kTriFs = R"(
in vec3 v_pos;
in vec3 v_world;
in vec3 v_normal;
in vec3 v_color;
out vec4 o_color;
void main() {
  vec3 to_eye = normalize(-v_pos);
  vec3 n = normalize(v_normal);
  if (dot(n, to_eye) < 0.0) n = -n;  // meshes may be seen from inside
  o_color = vec4(encode_srgb(shade(v_color, n, to_eye, tool_light(v_world, dot(n, u_up_view)))), 1.0);
}
)";

inline constexpr const char* kGroundCommon = R"(
uniform vec2 u_ground_center;
uniform float u_ground_half;
uniform float u_ground_z;
uniform float u_grid_step;
uniform vec3 u_background;   // linear
uniform sampler2D u_shadow;  // darkening 0..1 over the ground square, seen from above
uniform float u_supersample;  // samples per output pixel side: grid lines keep their width in output pixels
vec3 ground_color(vec2 xy) {
  vec2 g = xy / u_grid_step;
  vec2 fw = max(fwidth(g) * u_supersample, vec2(1e-6));
  vec2 d = abs(fract(g - 0.5) - 0.5) / fw;
  float minor = 1.0 - min(min(d.x, d.y), 1.0);
  vec2 g5 = g / 5.0;
  vec2 d5 = abs(fract(g5 - 0.5) - 0.5) / max(fwidth(g5) * u_supersample, vec2(1e-6));
  float major = 1.0 - min(min(d5.x, d5.y) * 0.6, 1.0);
  vec3 base = vec3(0.055, 0.058, 0.062);
  vec3 col = mix(base, vec3(0.16, 0.17, 0.18), minor * 0.9);
  col = mix(col, vec3(0.28, 0.29, 0.31), major);
  float r = length(xy - u_ground_center) / u_ground_half;
  float fade = 1.0 - smoothstep(0.45, 1.0, r);
  vec2 uv = (xy - u_ground_center) / (2.0 * u_ground_half) + 0.5;
  col *= 1.0 - 0.65 * texture(u_shadow, uv).r;
  return mix(u_background, col, fade);
}
)";

inline constexpr const char* kGroundVs = R"(
uniform mat4 u_view;
uniform mat4 u_proj;
uniform vec2 u_ground_center;
uniform float u_ground_half;
uniform float u_ground_z;
out vec2 v_xy;
void main() {
  vec2 corner = vec2((gl_VertexID & 1) != 0 ? 1.0 : -1.0, (gl_VertexID & 2) != 0 ? 1.0 : -1.0);
  vec2 xy = u_ground_center + u_ground_half * corner;
  v_xy = xy;
  gl_Position = u_proj * (u_view * vec4(xy, u_ground_z, 1.0));
}
)";

inline constexpr const char* kGroundFs = R"(
in vec2 v_xy;
out vec4 o_color;
void main() { o_color = vec4(encode_srgb(ground_color(v_xy)), 1.0); }
)";

// Blob shadows, straight down, drawn from above into the shadow texture that
// covers the ground square. Discs add up (saturating at 1), so the shadow of
// a lattice is even where the discs of its spheres overlap.
inline constexpr const char* kShadowCommon = R"(
uniform vec2 u_ground_center;
uniform float u_ground_half;
uniform float u_ground_z;
vec4 ground_square(vec2 xy) { return vec4((xy - u_ground_center) / u_ground_half, 0.0, 1.0); }
// Lighter for objects high above the ground.
float strength(float height, float scale) {
  return mix(1.0, 0.45, clamp(height / scale, 0.0, 1.0));
}
)";

inline constexpr const char* kSphereShadowVs = R"(
layout(location = 0) in vec4 a_sphere;
out vec2 v_local;
flat out float v_strength;
void main() {
  vec2 corner = vec2((gl_VertexID & 1) != 0 ? 1.0 : -1.0, (gl_VertexID & 2) != 0 ? 1.0 : -1.0);
  vec2 xy = a_sphere.xy + 1.8 * a_sphere.w * corner;
  v_local = corner;
  float height = a_sphere.z - a_sphere.w - u_ground_z;
  v_strength = a_sphere.z < u_ground_z ? 0.0 : strength(height, 0.5 * u_ground_half);
  gl_Position = ground_square(xy);
}
)";

inline constexpr const char* kSphereShadowFs = R"(
in vec2 v_local;
flat in float v_strength;
out vec4 o_color;
void main() {
  float d2 = min(dot(v_local, v_local), 1.0);
  float cover = (1.0 - d2) * (1.0 - d2);
  o_color = vec4(v_strength * cover, 0.0, 0.0, 1.0);
}
)";

// Shadows of boxes and meshes: their triangles flattened onto the ground.
inline constexpr const char* kTriShadowVs = R"(
layout(location = 0) in vec3 a_pos;
uniform float u_layers;  // 2: only the downward faces of closed surfaces are drawn
flat out float v_strength;
void main() {
  v_strength = a_pos.z < u_ground_z ? 0.0 : u_layers * strength(a_pos.z - u_ground_z, 0.5 * u_ground_half);
  gl_Position = ground_square(a_pos.xy);
}
)";

inline constexpr const char* kTriShadowFs = R"(
flat in float v_strength;
out vec4 o_color;
void main() { o_color = vec4(v_strength, 0.0, 0.0, 1.0); }
)";

// The tools' shadow map (kToolShadow): the undersides of the boxes seen from
// straight above, orthographic over the ground square; the depth test keeps
// the highest underside, and each texel gets (1, its height 0..1).
inline constexpr const char* kToolMapVs = R"(
layout(location = 0) in vec3 a_pos;
uniform vec2 u_ground_center;
uniform float u_ground_half;
uniform vec2 u_tool_z;
out float v_height;
void main() {
  float h = clamp((a_pos.z - u_tool_z.x) / u_tool_z.y, 0.0, 1.0);
  v_height = h;
  gl_Position = vec4((a_pos.xy - u_ground_center) / u_ground_half, 0.999 - 1.998 * h, 1.0);
}
)";

inline constexpr const char* kToolMapFs = R"(
in float v_height;
out vec4 o_color;
void main() { o_color = vec4(1.0, v_height, 0.0, 1.0); }
)";

inline constexpr const char* kLineVs = R"(
layout(location = 0) in vec3 a_pos;
layout(location = 1) in vec4 a_color;
uniform mat4 u_view;
uniform mat4 u_proj;
out vec3 v_color;
void main() {
  v_color = a_color.rgb;
  gl_Position = u_proj * (u_view * vec4(a_pos, 1.0));
}
)";

inline constexpr const char* kLineFs = R"(
in vec3 v_color;
out vec4 o_color;
void main() { o_color = vec4(encode_srgb(v_color), 1.0); }
)";

// Overlay: pixel coordinates, y down, colours already sRGB.
inline constexpr const char* kOverlayVs = R"(
layout(location = 0) in vec2 a_pos;
layout(location = 1) in vec4 a_color;
uniform vec2 u_size;
out vec4 v_color;
void main() {
  v_color = a_color;
  gl_Position = vec4(2.0 * a_pos.x / u_size.x - 1.0, 1.0 - 2.0 * a_pos.y / u_size.y, 0.0, 1.0);
}
)";

inline constexpr const char* kOverlayFs = R"(
in vec4 v_color;
out vec4 o_color;
void main() { o_color = v_color; }
)";

// Supersampling's resolve: each output pixel is the mean of its f x f
// samples, averaged in linear light (the samples are gamma-2 encoded), then
// encoded again. A full-screen triangle; the texture is f times the output.
inline constexpr const char* kResolveVs = R"(
void main() {
  vec2 p = vec2(float((gl_VertexID & 1) << 2), float((gl_VertexID & 2) << 1)) - 1.0;
  gl_Position = vec4(p, 0.0, 1.0);
}
)";

inline constexpr const char* kResolveFs = R"(
uniform sampler2D u_samples;
uniform int u_factor;
out vec4 o_color;
void main() {
  ivec2 base = ivec2(gl_FragCoord.xy) * u_factor;
  vec3 sum = vec3(0.0);
  for (int j = 0; j < u_factor; ++j) {
    for (int i = 0; i < u_factor; ++i) {
      vec3 c = texelFetch(u_samples, base + ivec2(i, j), 0).rgb;
      sum += c * c;
    }
  }
  o_color = vec4(sqrt(sum / float(u_factor * u_factor)), 1.0);
}
)";

// The edge filter (--antialias edge): the scene drawn at one sample a pixel
// into a texture the image's size, then two full-screen passes (kResolveVs)
// into the image. llvmpipe runs every branch of a shader for every pixel, so
// the costly part cannot be skipped by an `if`; the depth test can skip it:
//   1. kEdgeDetectFs copies each pixel and marks it with its depth: 0 where
//      the pixel and its four neighbours span more luminance than the
//      threshold (an edge), 1 elsewhere (flat or smoothly lit).
//   2. kEdgeFilterFs is drawn at depth 0.5 with GL_GREATER, so only marked
//      pixels run it. It takes the step's orientation from the second
//      differences across the rows against those across the columns (3x3
//      block), and blends the pixel toward the neighbour across the step that
//      differs from it most. How much: from the pixel, walk along the step both
//      ways (strides 1, 2, 3, 5, 8, 12) while the pair straddling it keeps the
//      step's mid luminance; on a staircase, the pixels near an end of a stair
//      take more of the neighbour the nearer that end is (up to half),
//      provided that end turns toward the neighbour's side, so stairs become a
//      ramp. A lone detail (a pixel unlike its whole block) takes a share from
//      the block's contrast instead, so thin features are softened, not lost.
// The blend is done in linear light (the samples are gamma-2 encoded), like
// the resolve's. Texels are fetched, not filtered (fetches cost a third here).
inline constexpr const char* kEdgeCommon = R"(
uniform sampler2D u_image;
const float kMinContrast = 0.05;   // luminance span below which a pixel is left alone
const float kRelContrast = 0.125;  // ... or below this share of the brightest
ivec2 g_last;                      // the last texel
vec3 at(ivec2 p) { return texelFetch(u_image, clamp(p, ivec2(0), g_last), 0).rgb; }
float lum(vec3 c) { return dot(c, vec3(0.299, 0.587, 0.114)); }
float lum_at(ivec2 p) { return lum(at(p)); }
// A pixel with its four neighbours: colour, luminances, their span; is_flat: below the threshold.
struct Cross { vec3 c; float lc, ln, ls, le, lw, span; bool is_flat; };
Cross cross_at(ivec2 p) {
  g_last = textureSize(u_image, 0) - 1;
  Cross x;
  x.c = at(p);
  x.lc = lum(x.c);
  x.ln = lum_at(p + ivec2(0, 1));
  x.ls = lum_at(p - ivec2(0, 1));
  x.le = lum_at(p + ivec2(1, 0));
  x.lw = lum_at(p - ivec2(1, 0));
  float hi = max(max(max(x.ln, x.ls), max(x.le, x.lw)), x.lc);
  float lo = min(min(min(x.ln, x.ls), min(x.le, x.lw)), x.lc);
  x.span = hi - lo;
  x.is_flat = x.span < max(kMinContrast, kRelContrast * hi);
  return x;
}
)";

inline constexpr const char* kEdgeDetectFs = R"(
out vec4 o_color;
void main() {
  Cross x = cross_at(ivec2(gl_FragCoord.xy));
  o_color = vec4(x.c, 1.0);
  gl_FragDepth = x.is_flat ? 1.0 : 0.0;
}
)";

inline constexpr const char* kEdgeFilterFs = R"(
out vec4 o_color;
float g_mid, g_tolerance;
ivec2 g_across;
// The pair straddling the step at q differs from the step's mid luminance.
float off_step(ivec2 q) { return 0.5 * (lum_at(q) + lum_at(q + g_across)) - g_mid; }
void main() {
  ivec2 p = ivec2(gl_FragCoord.xy);
  Cross x = cross_at(p);
  vec3 c = x.c;
  float lc = x.lc, ln = x.ln, ls = x.ls, le = x.le, lw = x.lw, span = x.span;
  if (x.is_flat) {  // not marked by kEdgeDetectFs; kept in case
    o_color = vec4(c, 1.0);
    return;
  }
  float lne = lum_at(p + ivec2(1, 1)), lnw = lum_at(p + ivec2(-1, 1));
  float lse = lum_at(p + ivec2(1, -1)), lsw = lum_at(p + ivec2(-1, -1));
  float across_rows = 2.0 * abs(ln + ls - 2.0 * lc) + abs(lne + lse - 2.0 * le) + abs(lnw + lsw - 2.0 * lw);
  float across_cols = 2.0 * abs(le + lw - 2.0 * lc) + abs(lne + lnw - 2.0 * ln) + abs(lse + lsw - 2.0 * ls);
  bool along_x = across_rows >= across_cols;
  float l_plus = along_x ? ln : le, l_minus = along_x ? ls : lw;
  bool plus = abs(l_plus - lc) >= abs(l_minus - lc);
  float l_side = plus ? l_plus : l_minus;
  g_across = (along_x ? ivec2(0, 1) : ivec2(1, 0)) * (plus ? 1 : -1);
  ivec2 along = along_x ? ivec2(1, 0) : ivec2(0, 1);
  g_mid = 0.5 * (lc + l_side);
  g_tolerance = 0.25 * abs(l_side - lc);
  // Each way is walked until it ends (llvmpipe does all the lookups anyway).
  const int kStrides[6] = int[6](1, 2, 3, 5, 8, 12);
  float dist_back = 18.0, dist_fwd = 18.0, end_back = 0.0, end_fwd = 0.0;
  bool open_back = true, open_fwd = true;
  for (int i = 0; i < 6; ++i) {
    if (open_back) {
      float d = off_step(p - kStrides[i] * along);
      if (abs(d) >= g_tolerance) { open_back = false; dist_back = float(kStrides[i]); end_back = d; }
    }
    if (open_fwd) {
      float d = off_step(p + kStrides[i] * along);
      if (abs(d) >= g_tolerance) { open_fwd = false; dist_fwd = float(kStrides[i]); end_fwd = d; }
    }
  }
  float end = dist_back < dist_fwd ? end_back : end_fwd;
  float nearest = min(dist_back, dist_fwd);
  // The nearer end must turn toward the side's luminance, away from the pixel's.
  bool turns = end != 0.0 && ((end < 0.0) != (lc - g_mid < 0.0));
  float stair = turns ? 0.5 - (nearest - 0.5) / (dist_back + dist_fwd - 1.0) : 0.0;
  // A lone detail: the pixel against the mean of its block.
  float block = (2.0 * (ln + ls + le + lw) + lne + lnw + lse + lsw) / 12.0;
  float lone = clamp(abs(block - lc) / span, 0.0, 1.0);
  lone = lone * lone * (3.0 - 2.0 * lone);
  float amount = max(stair, 0.5 * lone * lone);
  vec3 side = at(p + g_across);
  o_color = vec4(sqrt(mix(c * c, side * side, amount)), 1.0);
}
)";

}  // namespace sculpt::glsl
