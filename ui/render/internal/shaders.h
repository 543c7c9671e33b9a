#pragma once
// GLSL 3.30 core sources of the renderer. Everything is lit and blended in
// linear light into a floating-point target; kCompositeFragment converts to
// sRGB once, on output.

namespace cairn::render::internal {

inline constexpr const char* kVersion = "#version 330 core\n";

/// Shared by lit passes: background gradient, shadow lookup, lights.
inline constexpr const char* kCommon = R"GLSL(
uniform vec2 u_viewport;        // pixels
uniform vec2 u_viewport_origin; // pixels, bottom left in the render target
uniform vec3 u_background_top;
uniform vec3 u_background_horizon;

// Vertical studio gradient in screen space, shared by the background and the
// ground's fade so the horizon is seamless.
vec3 Background(vec2 frag_coord) {
  float t = clamp((frag_coord.y - u_viewport_origin.y) / u_viewport.y, 0.0, 1.0);
  return mix(u_background_horizon, u_background_top, smoothstep(0.15, 1.05, t));
}

uniform sampler2DShadow u_shadow_map;
uniform mat4 u_light_view_proj;
uniform int u_shadows;
uniform float u_shadow_texel;   // one shadow-map texel in texture units
uniform float u_shadow_radius;  // PCF radius, texels
uniform float u_normal_offset;  // m, along the normal, against acne

const vec2 kPoisson[16] = vec2[16](
  vec2(-0.94201624, -0.39906216), vec2(0.94558609, -0.76890725),
  vec2(-0.09418410, -0.92938870), vec2(0.34495938, 0.29387760),
  vec2(-0.91588581, 0.45771432), vec2(-0.81544232, -0.87912464),
  vec2(-0.38277543, 0.27676845), vec2(0.97484398, 0.75648379),
  vec2(0.44323325, -0.97511554), vec2(0.53742981, -0.47373420),
  vec2(-0.26496911, -0.41893023), vec2(0.79197514, 0.19090188),
  vec2(-0.24188840, 0.99706507), vec2(-0.81409955, 0.91437590),
  vec2(0.19984126, 0.78641367), vec2(0.14383161, -0.14100790));

// Fraction of the key light reaching `world` (1 = lit): 16 Poisson taps,
// each a hardware 2x2 comparison, for a soft penumbra.
float Shadow(vec3 world, vec3 normal, vec3 light) {
  if (u_shadows == 0) return 1.0;
  float facing = clamp(dot(normal, light), 0.0, 1.0);
  vec3 p = world + normal * u_normal_offset * (1.5 - facing);
  vec4 c = u_light_view_proj * vec4(p, 1.0);
  vec3 s = c.xyz / c.w * 0.5 + 0.5;
  if (s.z >= 1.0 || any(lessThan(s.xy, vec2(0.0))) || any(greaterThan(s.xy, vec2(1.0)))) return 1.0;
  // Four outer taps first: fully lit or fully shadowed pixels (most of
  // them) stop there; only the penumbra pays for all sixteen.
  float lit = 0.0;
  for (int i = 0; i < 4; ++i) {
    lit += texture(u_shadow_map, vec3(s.xy + kPoisson[i] * u_shadow_radius * u_shadow_texel, s.z));
  }
  if (lit == 0.0 || lit == 4.0) return lit / 4.0;
  for (int i = 4; i < 16; ++i) {
    lit += texture(u_shadow_map, vec3(s.xy + kPoisson[i] * u_shadow_radius * u_shadow_texel, s.z));
  }
  return lit / 16.0;
}

uniform vec3 u_eye;
uniform vec3 u_key_dir;    // towards the key light, unit
uniform vec3 u_key_color;
uniform vec3 u_fill_dir;   // towards the fill light, unit
uniform vec3 u_fill_color;
uniform vec3 u_sky_ambient;
uniform vec3 u_ground_ambient;
)GLSL";

inline constexpr const char* kMeshVertex = R"GLSL(
layout(location = 0) in vec3 a_position;
layout(location = 1) in vec3 a_normal;
layout(location = 2) in vec3 a_smooth_normal;
layout(location = 3) in vec3 a_color;
uniform mat4 u_model;
uniform mat3 u_normal_matrix;
uniform mat4 u_view_proj;
out vec3 v_world;
out vec3 v_normal;
out vec3 v_color;
out vec3 v_object;
void main() {
  vec4 world = u_model * vec4(a_position, 1.0);
  v_world = world.xyz;
  v_normal = u_normal_matrix * a_normal;
  v_color = a_color;
  v_object = a_position;
  gl_Position = u_view_proj * world;
}
)GLSL";

inline constexpr const char* kMeshFragment = R"GLSL(
in vec3 v_world;
in vec3 v_normal;
in vec3 v_color;
in vec3 v_object;
uniform vec3 u_base_color;
uniform int u_use_vertex_color;
uniform int u_stone_texture;
uniform int u_ghost;
uniform float u_ghost_opacity;
uniform int u_selected;
uniform vec3 u_selection_color;
out vec4 out_color;

float Hash(vec3 p) {
  p = fract(p * 0.3183099 + vec3(0.71, 0.113, 0.419));
  p *= 17.0;
  return fract(p.x * p.y * p.z * (p.x + p.y + p.z));
}
float Noise(vec3 x) {
  vec3 i = floor(x);
  vec3 f = fract(x);
  f = f * f * (3.0 - 2.0 * f);
  return mix(mix(mix(Hash(i), Hash(i + vec3(1, 0, 0)), f.x),
                 mix(Hash(i + vec3(0, 1, 0)), Hash(i + vec3(1, 1, 0)), f.x), f.y),
             mix(mix(Hash(i + vec3(0, 0, 1)), Hash(i + vec3(1, 0, 1)), f.x),
                 mix(Hash(i + vec3(0, 1, 1)), Hash(i + vec3(1, 1, 1)), f.x), f.y), f.z);
}
// Stone-like mottling in the stone's own frame (it moves with the stone).
float Mottle(vec3 p) {
  float n = 0.6 * Noise(p * 55.0) + 0.4 * Noise(p * 210.0);
  return 0.84 + 0.32 * n;
}

void main() {
  vec3 n = normalize(v_normal);
  if (!gl_FrontFacing) n = -n;
  vec3 v = normalize(u_eye - v_world);
  vec3 albedo = u_use_vertex_color == 1 ? v_color : u_base_color;
  if (u_stone_texture == 1) albedo *= Mottle(v_object);

  float shadow = u_ghost == 1 ? 1.0 : Shadow(v_world, n, u_key_dir);
  float key = max(dot(n, u_key_dir), 0.0) * shadow;
  // Wrapped fill so the shadowed side keeps its shape.
  float fill = max((dot(n, u_fill_dir) + 0.3) / 1.3, 0.0);
  vec3 ambient = mix(u_ground_ambient, u_sky_ambient, n.z * 0.5 + 0.5);
  // Cheap contact occlusion: the last centimetres above the ground darken.
  float occlusion = mix(0.55, 1.0, smoothstep(0.0, 0.025, v_world.z));
  vec3 h = normalize(u_key_dir + v);
  float specular = pow(max(dot(n, h), 0.0), 28.0) * 0.10 * shadow;
  float rim = pow(1.0 - max(dot(n, v), 0.0), 3.0);

  vec3 color = albedo * (u_key_color * key + u_fill_color * fill + ambient * occlusion) +
               u_key_color * specular + rim * 0.10 * u_sky_ambient;
  float alpha = 1.0;
  if (u_selected == 1) color = mix(color, u_selection_color * (0.35 + 0.65 * key), 0.22);
  if (u_ghost == 1) {
    // Flat-ish, saturated and rim-lit: reads as "not a real stone".
    color = u_base_color * (0.55 + 0.65 * max(dot(n, u_key_dir), 0.0)) + rim * 0.6 * u_base_color;
    alpha = clamp(u_ghost_opacity + 0.45 * rim, 0.0, 0.9);
  }
  out_color = vec4(color, alpha);
}
)GLSL";

inline constexpr const char* kShadowVertex = R"GLSL(
layout(location = 0) in vec3 a_position;
uniform mat4 u_model;
uniform mat4 u_light_view_proj;
void main() { gl_Position = u_light_view_proj * (u_model * vec4(a_position, 1.0)); }
)GLSL";

inline constexpr const char* kShadowFragment = R"GLSL(
void main() {}
)GLSL";

inline constexpr const char* kGroundVertex = R"GLSL(
layout(location = 0) in vec2 a_xy;
uniform mat4 u_view_proj;
out vec3 v_world;
void main() {
  v_world = vec3(a_xy, 0.0);
  gl_Position = u_view_proj * vec4(v_world, 1.0);
}
)GLSL";

inline constexpr const char* kGroundFragment = R"GLSL(
in vec3 v_world;
uniform vec3 u_ground_color;
uniform int u_grid;
uniform float u_grid_minor;  // m
uniform vec2 u_center;       // xy of the scene
uniform float u_radius;      // where the ground has faded out, m
out vec4 out_color;

float GridLines(vec2 p, float spacing, float width_px) {
  vec2 g = p / spacing;
  vec2 w = fwidth(g);
  vec2 d = abs(fract(g - 0.5) - 0.5) / max(w, vec2(1e-6));
  float line = 1.0 - clamp(min(d.x, d.y) - 0.5 * width_px + 0.5, 0.0, 1.0);
  // Fade lines that would crowd closer than a few pixels (moire).
  return line * (1.0 - smoothstep(0.12, 0.35, max(w.x, w.y)));
}

void main() {
  vec3 n = vec3(0.0, 0.0, 1.0);
  float shadow = Shadow(v_world, n, u_key_dir);
  float key = max(u_key_dir.z, 0.0) * shadow;
  vec3 light = u_key_color * key + u_fill_color * max(u_fill_dir.z, 0.0) + u_sky_ambient;
  vec3 color = u_ground_color * light;
  if (u_grid == 1) {
    float minor = GridLines(v_world.xy, u_grid_minor, 1.0);
    float major = GridLines(v_world.xy, u_grid_minor * 10.0, 1.6);
    color *= 1.0 - 0.16 * minor - 0.30 * major;
  }
  float r = length(v_world.xy - u_center) / u_radius;
  color = mix(color, Background(gl_FragCoord.xy), smoothstep(0.35, 1.0, r));
  out_color = vec4(color, 1.0);
}
)GLSL";

inline constexpr const char* kBackgroundVertex = R"GLSL(
void main() {
  vec2 p = vec2(float((gl_VertexID << 1) & 2), float(gl_VertexID & 2)) * 2.0 - 1.0;
  gl_Position = vec4(p, 1.0, 1.0);
}
)GLSL";

inline constexpr const char* kBackgroundFragment = R"GLSL(
out vec4 out_color;
void main() { out_color = vec4(Background(gl_FragCoord.xy), 1.0); }
)GLSL";

/// Screen-space lines, arrow heads and flat fills: each vertex names a world
/// segment (p0, p1), where along it it sits (offset.z: 0 at p0, 1 at p1) and
/// a pixel offset (offset.x along the segment's screen direction, offset.y
/// across it).
inline constexpr const char* kLineVertex = R"GLSL(
layout(location = 0) in vec3 a_p0;
layout(location = 1) in vec3 a_p1;
layout(location = 2) in vec3 a_offset;
layout(location = 3) in vec4 a_color;
layout(location = 4) in float a_dash;
uniform mat4 u_view_proj;
uniform vec2 u_viewport;
uniform float u_depth_bias;
out vec4 v_color;
out float v_along;
out float v_dash;
void main() {
  vec4 c0 = u_view_proj * vec4(a_p0, 1.0);
  vec4 c1 = u_view_proj * vec4(a_p1, 1.0);
  vec2 s0 = c0.xy / c0.w * 0.5 * u_viewport;
  vec2 s1 = c1.xy / c1.w * 0.5 * u_viewport;
  vec2 d = s1 - s0;
  float len = length(d);
  vec2 dir = len > 1e-4 ? d / len : vec2(1.0, 0.0);
  vec2 perp = vec2(-dir.y, dir.x);
  vec4 c = mix(c0, c1, a_offset.z);
  c.xy += (a_offset.x * dir + a_offset.y * perp) / (0.5 * u_viewport) * c.w;
  c.z -= u_depth_bias * c.w;
  v_color = a_color;
  v_along = a_offset.z * len + a_offset.x;
  v_dash = a_dash;
  gl_Position = c;
}
)GLSL";

inline constexpr const char* kLineFragment = R"GLSL(
in vec4 v_color;
in float v_along;
in float v_dash;
uniform float u_opacity;
out vec4 out_color;
void main() {
  if (v_dash > 0.0 && fract(v_along / v_dash) > 0.6) discard;
  out_color = vec4(v_color.rgb, v_color.a * u_opacity);
}
)GLSL";

inline constexpr const char* kMarkerVertex = R"GLSL(
layout(location = 0) in vec3 a_center;
layout(location = 1) in vec2 a_corner;
layout(location = 2) in vec4 a_color;
layout(location = 3) in vec2 a_params;  // radius px, style
uniform mat4 u_view_proj;
uniform vec2 u_viewport;
out vec2 v_px;
out vec4 v_color;
flat out float v_radius;
flat out int v_style;
void main() {
  vec4 c = u_view_proj * vec4(a_center, 1.0);
  float extent = a_params.x + 1.5;
  c.xy += a_corner * extent / (0.5 * u_viewport) * c.w;
  c.z -= 0.002 * c.w;
  v_px = a_corner * extent;
  v_color = a_color;
  v_radius = a_params.x;
  v_style = int(a_params.y + 0.5);
  gl_Position = c;
}
)GLSL";

inline constexpr const char* kMarkerFragment = R"GLSL(
in vec2 v_px;
in vec4 v_color;
flat in float v_radius;
flat in int v_style;
uniform float u_opacity;
out vec4 out_color;
void main() {
  float d = length(v_px);
  float coverage = clamp(v_radius - d + 0.5, 0.0, 1.0);
  if (coverage <= 0.0) discard;
  vec3 dark = vec3(0.02);
  float rim = smoothstep(v_radius - 2.2, v_radius - 1.2, d);
  vec3 color = v_color.rgb;
  if (v_style == 1) {  // centre of mass: quartered disc
    color = (v_px.x * v_px.y > 0.0) ? dark : vec3(0.95);
  } else if (v_style == 2) {  // ring
    coverage *= smoothstep(v_radius - 3.2, v_radius - 2.2, d);
    rim = 0.0;
  }
  color = mix(color, dark, rim);
  out_color = vec4(color, v_color.a * coverage * u_opacity);
}
)GLSL";

inline constexpr const char* kOutlineVertex = R"GLSL(
layout(location = 0) in vec3 a_position;
layout(location = 2) in vec3 a_smooth_normal;
uniform mat4 u_model;
uniform mat3 u_normal_matrix;
uniform mat4 u_view_proj;
uniform vec2 u_viewport;
uniform float u_width_px;
void main() {
  vec4 c = u_view_proj * (u_model * vec4(a_position, 1.0));
  vec4 n = u_view_proj * vec4(u_normal_matrix * a_smooth_normal, 0.0);
  vec2 dir = length(n.xy) > 1e-6 ? normalize(n.xy) : vec2(0.0);
  c.xy += dir * u_width_px / (0.5 * u_viewport) * c.w;
  gl_Position = c;
}
)GLSL";

inline constexpr const char* kFlatFragment = R"GLSL(
uniform vec4 u_color;
out vec4 out_color;
void main() { out_color = u_color; }
)GLSL";

inline constexpr const char* kCompositeFragment = R"GLSL(
uniform sampler2D u_hdr;
uniform float u_exposure;
out vec4 out_color;

vec3 ToSrgb(vec3 c) {
  c = clamp(c, 0.0, 1.0);
  return mix(c * 12.92, 1.055 * pow(c, vec3(1.0 / 2.4)) - 0.055, step(vec3(0.0031308), c));
}
// Identity below 0.8, then a smooth shoulder: highlights roll off instead of clipping.
vec3 Shoulder(vec3 c) {
  vec3 over = max(c - 0.8, 0.0);
  return min(c, 0.8) + 0.2 * (1.0 - exp(-over / 0.2));
}
float Bayer4(ivec2 p) {
  int m[16] = int[16](0, 8, 2, 10, 12, 4, 14, 6, 3, 11, 1, 9, 15, 7, 13, 5);
  return (float(m[(p.y & 3) * 4 + (p.x & 3)]) + 0.5) / 16.0;
}
void main() {
  ivec2 p = ivec2(gl_FragCoord.xy - u_viewport_origin);
  vec3 c = texelFetch(u_hdr, p, 0).rgb * u_exposure;
  vec2 uv = (vec2(p) + 0.5) / u_viewport - 0.5;
  c *= 1.0 - 0.18 * dot(uv, uv);  // gentle vignette
  vec3 srgb = ToSrgb(Shoulder(c));
  srgb += (Bayer4(p) - 0.5) / 255.0;  // ordered dither against banding
  out_color = vec4(srgb, 1.0);
}
)GLSL";

/// Text and label boxes, in pixels from the viewport's top left.
inline constexpr const char* kScreenVertex = R"GLSL(
layout(location = 0) in vec2 a_px;
layout(location = 1) in vec2 a_uv;
layout(location = 2) in vec4 a_color;
uniform vec2 u_viewport;
out vec2 v_uv;
out vec4 v_color;
void main() {
  v_uv = a_uv;
  v_color = a_color;
  gl_Position = vec4(a_px.x / u_viewport.x * 2.0 - 1.0, 1.0 - a_px.y / u_viewport.y * 2.0, 0.0, 1.0);
}
)GLSL";

inline constexpr const char* kTextFragment = R"GLSL(
in vec2 v_uv;
in vec4 v_color;
uniform sampler2D u_atlas;
out vec4 out_color;
void main() { out_color = vec4(v_color.rgb, v_color.a * texture(u_atlas, v_uv).r); }
)GLSL";

/// Rounded box: v_uv is the pixel position relative to the box centre, and
/// the colour's alpha is the box's; u_box = half size (px), corner radius.
inline constexpr const char* kBoxFragment = R"GLSL(
in vec2 v_uv;
in vec4 v_color;
uniform vec3 u_box;
out vec4 out_color;
void main() {
  vec2 q = abs(v_uv) - u_box.xy + u_box.z;
  float d = length(max(q, 0.0)) + min(max(q.x, q.y), 0.0) - u_box.z;
  out_color = vec4(v_color.rgb, v_color.a * clamp(0.5 - d, 0.0, 1.0));
}
)GLSL";

}  // namespace cairn::render::internal
