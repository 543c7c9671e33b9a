#include "ui/render/renderer.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <stdexcept>
#include <string>
#include <unordered_map>
#include <vector>

#include "engine/core/error.h"
#include "ui/render/internal/font_atlas.h"
#include "ui/render/internal/gl_objects.h"
#include "ui/render/internal/shaders.h"

namespace cairn::render {

using internal::Program;
using internal::VertexArray;

namespace {

std::string Source(std::initializer_list<const char*> parts) {
  std::string source;
  for (const char* part : parts) source += part;
  return source;
}

Eigen::Matrix4f ToGl(const Eigen::Matrix4d& m) {
  return m.cast<float>();
}

/// A mesh on the GPU: de-indexed where normals split at creases, so boxes
/// stay crisp and scanned stones stay smooth.
struct GpuMesh {
  VertexArray arrays;
  GLsizei index_count = 0;
  bool has_colors = false;
  std::weak_ptr<const geometry::TriangleMesh> source;
  bool used = false;
};

/// The linear target. (Packed R11F_G11F_B10F measured no faster on llvmpipe
/// and has less precision in the darks, so half floats it is.)
constexpr GLenum kHdrFormat = GL_RGBA16F;

constexpr int kMeshStride = 12;  // position, normal, smooth normal, colour

void Upload(const geometry::TriangleMesh& mesh, GpuMesh* gpu) {
  const int vertex_count = static_cast<int>(mesh.vertices.size());
  const bool has_colors = mesh.colors.size() == mesh.vertices.size() && !mesh.colors.empty();
  std::vector<Eigen::Vector3d> face_normals(mesh.faces.size());  // area-weighted
  std::vector<std::vector<int>> faces_of_vertex(static_cast<size_t>(vertex_count));
  std::vector<Eigen::Vector3d> smooth(static_cast<size_t>(vertex_count), Eigen::Vector3d::Zero());
  for (size_t f = 0; f < mesh.faces.size(); ++f) {
    const Eigen::Vector3i& face = mesh.faces[f];
    if ((face.array() < 0).any() || (face.array() >= vertex_count).any()) {
      throw std::invalid_argument("Renderer: mesh face " + std::to_string(f) +
                                  " indexes a vertex that does not exist");
    }
    face_normals[f] = (mesh.vertices[face[1]] - mesh.vertices[face[0]])
                          .cross(mesh.vertices[face[2]] - mesh.vertices[face[0]]);
    for (int k = 0; k < 3; ++k) {
      faces_of_vertex[face[k]].push_back(static_cast<int>(f));
      smooth[face[k]] += face_normals[f];
    }
  }
  // Faces meeting at more than ~40 degrees keep separate normals.
  const double crease_cos = std::cos(40.0 * 3.14159265358979 / 180.0);
  std::vector<float> data;
  std::vector<unsigned> indices;
  std::vector<std::vector<std::pair<Eigen::Vector3f, unsigned>>> emitted(
      static_cast<size_t>(vertex_count));
  data.reserve(mesh.vertices.size() * kMeshStride);
  indices.reserve(mesh.faces.size() * 3);
  for (size_t f = 0; f < mesh.faces.size(); ++f) {
    const Eigen::Vector3d own = face_normals[f].normalized();
    for (int k = 0; k < 3; ++k) {
      const int v = mesh.faces[f][k];
      Eigen::Vector3d sum = Eigen::Vector3d::Zero();
      for (int g : faces_of_vertex[v]) {
        if (face_normals[g].normalized().dot(own) >= crease_cos) sum += face_normals[g];
      }
      Eigen::Vector3f normal =
          (sum.squaredNorm() > 0 ? sum.normalized() : Eigen::Vector3d::UnitZ()).cast<float>();
      unsigned index = 0;
      bool found = false;
      for (const auto& [existing, existing_index] : emitted[v]) {
        if (existing.dot(normal) > 0.9999f) {
          index = existing_index;
          found = true;
          break;
        }
      }
      if (!found) {
        index = static_cast<unsigned>(data.size() / kMeshStride);
        emitted[v].emplace_back(normal, index);
        const Eigen::Vector3f p = mesh.vertices[v].cast<float>();
        const Eigen::Vector3f s =
            (smooth[v].squaredNorm() > 0 ? smooth[v].normalized() : Eigen::Vector3d::UnitZ())
                .cast<float>();
        const Eigen::Vector3f c = has_colors ? mesh.colors[v] : Eigen::Vector3f(0.6f, 0.6f, 0.6f);
        data.insert(data.end(), {p.x(), p.y(), p.z(), normal.x(), normal.y(), normal.z(), s.x(),
                                 s.y(), s.z(), c.x(), c.y(), c.z()});
      }
      indices.push_back(index);
    }
  }
  glBindVertexArray(gpu->arrays.vao);
  glBindBuffer(GL_ARRAY_BUFFER, gpu->arrays.vbo);
  glBufferData(GL_ARRAY_BUFFER, static_cast<GLsizeiptr>(data.size() * sizeof(float)), data.data(),
               GL_STATIC_DRAW);
  if (gpu->arrays.ibo == 0) glGenBuffers(1, &gpu->arrays.ibo);
  glBindBuffer(GL_ELEMENT_ARRAY_BUFFER, gpu->arrays.ibo);
  glBufferData(GL_ELEMENT_ARRAY_BUFFER, static_cast<GLsizeiptr>(indices.size() * sizeof(unsigned)),
               indices.data(), GL_STATIC_DRAW);
  for (int a = 0; a < 4; ++a) gpu->arrays.Attribute(a, 3, kMeshStride, a * 3);
  gpu->index_count = static_cast<GLsizei>(indices.size());
  gpu->has_colors = has_colors;
  glBindVertexArray(0);
}

/// Screen-space line, arrow and fill geometry (see kLineVertex).
class LineBatch {
 public:
  static constexpr int kStride = 14;

  void Segment(const Eigen::Vector3d& a, const Eigen::Vector3d& b, const Eigen::Vector4f& color,
               float width, bool arrow, bool dashed) {
    const float half = std::max(width, 0.5f) * 0.5f;
    const float dash = dashed ? std::max(8.0f, width * 4.0f) : 0.0f;
    const float head_length = std::max(width * 4.5f, 10.0f);
    const float head_half = std::max(width * 2.2f, 4.5f);
    const float end = arrow ? -head_length * 0.85f : half;
    Vertex(a, b, -half, -half, 0, color, dash);
    Vertex(a, b, -half, half, 0, color, dash);
    Vertex(a, b, end, -half, 1, color, dash);
    Vertex(a, b, end, -half, 1, color, dash);
    Vertex(a, b, -half, half, 0, color, dash);
    Vertex(a, b, end, half, 1, color, dash);
    if (arrow) {
      Vertex(a, b, 0, 0, 1, color, 0);
      Vertex(a, b, -head_length, -head_half, 1, color, 0);
      Vertex(a, b, -head_length, head_half, 1, color, 0);
    }
  }

  /// A flat triangle (no screen offset).
  void Triangle(const Eigen::Vector3d& p, const Eigen::Vector3d& q, const Eigen::Vector3d& r,
                const Eigen::Vector4f& color) {
    for (const Eigen::Vector3d* v : {&p, &q, &r}) Vertex(*v, *v, 0, 0, 0, color, 0);
  }

  bool empty() const { return data_.empty(); }
  void Clear() { data_.clear(); }
  GLsizei vertex_count() const { return static_cast<GLsizei>(data_.size() / kStride); }
  const std::vector<float>& data() const { return data_; }

 private:
  void Vertex(const Eigen::Vector3d& a, const Eigen::Vector3d& b, float along, float across,
              float t, const Eigen::Vector4f& color, float dash) {
    data_.insert(data_.end(),
                 {static_cast<float>(a.x()), static_cast<float>(a.y()), static_cast<float>(a.z()),
                  static_cast<float>(b.x()), static_cast<float>(b.y()), static_cast<float>(b.z()),
                  along, across, t, color.x(), color.y(), color.z(), color.w(), dash});
  }
  std::vector<float> data_;
};

Eigen::Vector4f WithAlpha(const Eigen::Vector3f& c, float alpha) {
  return {c.x(), c.y(), c.z(), alpha};
}

/// A round grid step (1, 2 or 5 times a power of ten) near `target`.
double NiceStep(double target) {
  const double power = std::pow(10.0, std::floor(std::log10(target)));
  for (double m : {1.0, 2.0, 5.0, 10.0}) {
    if (m * power >= target * 0.75) return m * power;
  }
  return 10.0 * power;
}

Eigen::Matrix4d LookAt(const Eigen::Vector3d& eye, const Eigen::Vector3d& center,
                       const Eigen::Vector3d& up_hint) {
  const Eigen::Vector3d back = (eye - center).normalized();
  Eigen::Vector3d right = up_hint.cross(back);
  if (right.squaredNorm() < 1e-12) right = Eigen::Vector3d::UnitX().cross(back);
  right.normalize();
  const Eigen::Vector3d up = back.cross(right);
  Eigen::Matrix4d view = Eigen::Matrix4d::Identity();
  view.block<1, 3>(0, 0) = right.transpose();
  view.block<1, 3>(1, 0) = up.transpose();
  view.block<1, 3>(2, 0) = back.transpose();
  view(0, 3) = -right.dot(eye);
  view(1, 3) = -up.dot(eye);
  view(2, 3) = -back.dot(eye);
  return view;
}

Eigen::Matrix4d Ortho(double l, double r, double b, double t, double n, double f) {
  Eigen::Matrix4d p = Eigen::Matrix4d::Identity();
  p(0, 0) = 2.0 / (r - l);
  p(1, 1) = 2.0 / (t - b);
  p(2, 2) = -2.0 / (f - n);
  p(0, 3) = -(r + l) / (r - l);
  p(1, 3) = -(t + b) / (t - b);
  p(2, 3) = -(f + n) / (f - n);
  return p;
}

}  // namespace

struct Renderer::Impl {
  Program mesh{"mesh",
               Source({internal::kVersion, internal::kCommon, internal::kMeshVertex}).c_str(),
               Source({internal::kVersion, internal::kCommon, internal::kMeshFragment}).c_str()};
  Program shadow{"shadow", Source({internal::kVersion, internal::kShadowVertex}).c_str(),
                 Source({internal::kVersion, internal::kShadowFragment}).c_str()};
  Program ground{
      "ground", Source({internal::kVersion, internal::kCommon, internal::kGroundVertex}).c_str(),
      Source({internal::kVersion, internal::kCommon, internal::kGroundFragment}).c_str()};
  Program background{
      "background",
      Source({internal::kVersion, internal::kCommon, internal::kBackgroundVertex}).c_str(),
      Source({internal::kVersion, internal::kCommon, internal::kBackgroundFragment}).c_str()};
  Program line{"line", Source({internal::kVersion, internal::kLineVertex}).c_str(),
               Source({internal::kVersion, internal::kLineFragment}).c_str()};
  Program marker{"marker", Source({internal::kVersion, internal::kMarkerVertex}).c_str(),
                 Source({internal::kVersion, internal::kMarkerFragment}).c_str()};
  Program outline{"outline", Source({internal::kVersion, internal::kOutlineVertex}).c_str(),
                  Source({internal::kVersion, internal::kFlatFragment}).c_str()};
  Program composite{
      "composite",
      Source({internal::kVersion, internal::kCommon, internal::kBackgroundVertex}).c_str(),
      Source({internal::kVersion, internal::kCommon, internal::kCompositeFragment}).c_str()};
  Program text{"text", Source({internal::kVersion, internal::kScreenVertex}).c_str(),
               Source({internal::kVersion, internal::kTextFragment}).c_str()};
  Program box{"label box", Source({internal::kVersion, internal::kScreenVertex}).c_str(),
              Source({internal::kVersion, internal::kBoxFragment}).c_str()};

  VertexArray ground_quad, lines, markers, screen;
  GLuint empty_vao = 0;

  // Shadow map.
  GLuint shadow_framebuffer = 0, shadow_texture = 0;
  int shadow_size = 0;

  // Linear HDR target: multisampled colour + depth/stencil, resolved to a texture.
  GLuint hdr_framebuffer = 0, hdr_color = 0, hdr_depth = 0;
  GLuint resolve_framebuffer = 0, resolve_texture = 0;
  int hdr_width = 0, hdr_height = 0, hdr_samples = -1;

  std::unordered_map<const geometry::TriangleMesh*, std::unique_ptr<GpuMesh>> meshes;
  internal::FontAtlas regular_font{internal::DefaultFontPath(false)};
  internal::FontAtlas bold_font{internal::DefaultFontPath(true)};
  Eigen::Vector2d clip_planes{0.01, 10.0};

  Impl() {
    glGenVertexArrays(1, &empty_vao);
    lines.Attribute(0, 3, LineBatch::kStride, 0);
    lines.Attribute(1, 3, LineBatch::kStride, 3);
    lines.Attribute(2, 3, LineBatch::kStride, 6);
    lines.Attribute(3, 4, LineBatch::kStride, 9);
    lines.Attribute(4, 1, LineBatch::kStride, 13);
    markers.Attribute(0, 3, 11, 0);
    markers.Attribute(1, 2, 11, 3);
    markers.Attribute(2, 4, 11, 5);
    markers.Attribute(3, 2, 11, 9);
    ground_quad.Attribute(0, 2, 2, 0);
    screen.Attribute(0, 2, 8, 0);
    screen.Attribute(1, 2, 8, 2);
    screen.Attribute(2, 4, 8, 4);
    glBindVertexArray(0);
    internal::CheckGl("Renderer setup");
  }

  ~Impl() {
    glDeleteVertexArrays(1, &empty_vao);
    DeleteShadow();
    DeleteHdr();
  }

  void DeleteShadow() {
    if (shadow_framebuffer != 0) glDeleteFramebuffers(1, &shadow_framebuffer);
    if (shadow_texture != 0) glDeleteTextures(1, &shadow_texture);
    shadow_framebuffer = shadow_texture = 0;
    shadow_size = 0;
  }

  void DeleteHdr() {
    if (hdr_framebuffer != 0) glDeleteFramebuffers(1, &hdr_framebuffer);
    if (hdr_color != 0) glDeleteRenderbuffers(1, &hdr_color);
    if (hdr_depth != 0) glDeleteRenderbuffers(1, &hdr_depth);
    if (resolve_framebuffer != 0) glDeleteFramebuffers(1, &resolve_framebuffer);
    if (resolve_texture != 0) glDeleteTextures(1, &resolve_texture);
    hdr_framebuffer = hdr_color = hdr_depth = resolve_framebuffer = resolve_texture = 0;
    hdr_width = hdr_height = 0;
    hdr_samples = -1;
  }

  void EnsureShadowMap(int size) {
    size = std::clamp(size, 256, 8192);
    if (size == shadow_size) return;
    DeleteShadow();
    glGenTextures(1, &shadow_texture);
    glBindTexture(GL_TEXTURE_2D, shadow_texture);
    glTexImage2D(GL_TEXTURE_2D, 0, GL_DEPTH_COMPONENT24, size, size, 0, GL_DEPTH_COMPONENT,
                 GL_UNSIGNED_INT, nullptr);
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_LINEAR);
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_LINEAR);
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_S, GL_CLAMP_TO_BORDER);
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_T, GL_CLAMP_TO_BORDER);
    const float border[] = {1.0f, 1.0f, 1.0f, 1.0f};
    glTexParameterfv(GL_TEXTURE_2D, GL_TEXTURE_BORDER_COLOR, border);
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_COMPARE_MODE, GL_COMPARE_REF_TO_TEXTURE);
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_COMPARE_FUNC, GL_LEQUAL);
    glGenFramebuffers(1, &shadow_framebuffer);
    glBindFramebuffer(GL_FRAMEBUFFER, shadow_framebuffer);
    glFramebufferTexture2D(GL_FRAMEBUFFER, GL_DEPTH_ATTACHMENT, GL_TEXTURE_2D, shadow_texture, 0);
    glDrawBuffer(GL_NONE);
    glReadBuffer(GL_NONE);
    if (glCheckFramebufferStatus(GL_FRAMEBUFFER) != GL_FRAMEBUFFER_COMPLETE) {
      DeleteShadow();
      throw EnvironmentError("OpenGL: the " + std::to_string(size) +
                             " px shadow map framebuffer is incomplete");
    }
    shadow_size = size;
  }

  bool TryHdr(int width, int height, int samples) {
    DeleteHdr();
    glGenFramebuffers(1, &hdr_framebuffer);
    glBindFramebuffer(GL_FRAMEBUFFER, hdr_framebuffer);
    glGenRenderbuffers(1, &hdr_color);
    glBindRenderbuffer(GL_RENDERBUFFER, hdr_color);
    glRenderbufferStorageMultisample(GL_RENDERBUFFER, samples > 1 ? samples : 0, kHdrFormat, width,
                                     height);
    glFramebufferRenderbuffer(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_RENDERBUFFER, hdr_color);
    glGenRenderbuffers(1, &hdr_depth);
    glBindRenderbuffer(GL_RENDERBUFFER, hdr_depth);
    glRenderbufferStorageMultisample(GL_RENDERBUFFER, samples > 1 ? samples : 0,
                                     GL_DEPTH24_STENCIL8, width, height);
    glFramebufferRenderbuffer(GL_FRAMEBUFFER, GL_DEPTH_STENCIL_ATTACHMENT, GL_RENDERBUFFER,
                              hdr_depth);
    const bool complete = glCheckFramebufferStatus(GL_FRAMEBUFFER) == GL_FRAMEBUFFER_COMPLETE;
    glGenTextures(1, &resolve_texture);
    glBindTexture(GL_TEXTURE_2D, resolve_texture);
    glTexImage2D(GL_TEXTURE_2D, 0, kHdrFormat, width, height, 0, GL_RGBA, GL_FLOAT, nullptr);
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_NEAREST);
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_NEAREST);
    glGenFramebuffers(1, &resolve_framebuffer);
    glBindFramebuffer(GL_FRAMEBUFFER, resolve_framebuffer);
    glFramebufferTexture2D(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_TEXTURE_2D, resolve_texture, 0);
    const bool resolve_complete =
        glCheckFramebufferStatus(GL_FRAMEBUFFER) == GL_FRAMEBUFFER_COMPLETE;
    glGetError();  // an unsupported sample count is reported as incomplete above
    if (!complete || !resolve_complete) return false;
    hdr_width = width;
    hdr_height = height;
    hdr_samples = samples;
    return true;
  }

  void EnsureHdr(int width, int height, int samples) {
    GLint max_samples = 1;
    glGetIntegerv(GL_MAX_SAMPLES, &max_samples);
    samples = std::clamp(samples, 1, std::max(1, static_cast<int>(max_samples)));
    if (width == hdr_width && height == hdr_height && samples == hdr_samples) return;
    if (TryHdr(width, height, samples)) return;
    if (samples > 1 && TryHdr(width, height, 1)) return;
    DeleteHdr();
    throw EnvironmentError("OpenGL: cannot make a " + std::to_string(width) + "x" +
                           std::to_string(height) +
                           " RGBA16F render target (out of memory, or no float rendering)");
  }

  GpuMesh& MeshFor(const std::shared_ptr<const geometry::TriangleMesh>& mesh) {
    auto& slot = meshes[mesh.get()];
    // A freed mesh's address may be reused by a new one: check identity.
    if (slot && slot->source.lock() != mesh) slot.reset();
    if (!slot) {
      slot = std::make_unique<GpuMesh>();
      slot->source = mesh;
      Upload(*mesh, slot.get());
    }
    slot->used = true;
    return *slot;
  }

  void SetLights(const Program& program, const Camera& camera, const Eigen::Vector3d& key,
                 const Eigen::Vector3d& fill, const Viewport& viewport,
                 const RenderOptions& options, const Eigen::Vector2f& origin) const {
    program.Set("u_viewport", Eigen::Vector2f(viewport.width, viewport.height));
    program.Set("u_viewport_origin", origin);
    program.Set("u_background_top", options.background_top);
    program.Set("u_background_horizon", options.background_horizon);
    program.Set("u_eye", Eigen::Vector3f(camera.Eye().cast<float>()));
    program.Set("u_key_dir", Eigen::Vector3f(key.cast<float>()));
    program.Set("u_key_color", Eigen::Vector3f(1.55f, 1.47f, 1.36f));
    program.Set("u_fill_dir", Eigen::Vector3f(fill.cast<float>()));
    program.Set("u_fill_color", Eigen::Vector3f(0.26f, 0.29f, 0.34f));
    program.Set("u_sky_ambient", Eigen::Vector3f(0.30f, 0.33f, 0.38f));
    program.Set("u_ground_ambient", Eigen::Vector3f(0.16f, 0.145f, 0.13f));
  }

  void DrawLines(const LineBatch& batch, const Eigen::Matrix4f& view_proj, const Viewport& viewport,
                 float opacity, float depth_bias) {
    if (batch.empty()) return;
    line.Use();
    line.Set("u_view_proj", view_proj);
    line.Set("u_viewport", Eigen::Vector2f(viewport.width, viewport.height));
    line.Set("u_opacity", opacity);
    line.Set("u_depth_bias", depth_bias);
    glBindVertexArray(lines.vao);
    glBindBuffer(GL_ARRAY_BUFFER, lines.vbo);
    glBufferData(GL_ARRAY_BUFFER, static_cast<GLsizeiptr>(batch.data().size() * sizeof(float)),
                 batch.data().data(), GL_STREAM_DRAW);
    glDrawArrays(GL_TRIANGLES, 0, batch.vertex_count());
  }

  void DrawMarkers(const std::vector<float>& data, const Eigen::Matrix4f& view_proj,
                   const Viewport& viewport, float opacity) {
    if (data.empty()) return;
    marker.Use();
    marker.Set("u_view_proj", view_proj);
    marker.Set("u_viewport", Eigen::Vector2f(viewport.width, viewport.height));
    marker.Set("u_opacity", opacity);
    glBindVertexArray(markers.vao);
    glBindBuffer(GL_ARRAY_BUFFER, markers.vbo);
    glBufferData(GL_ARRAY_BUFFER, static_cast<GLsizeiptr>(data.size() * sizeof(float)), data.data(),
                 GL_STREAM_DRAW);
    glDrawArrays(GL_TRIANGLES, 0, static_cast<GLsizei>(data.size() / 11));
  }

  void DrawLabels(const Scene& scene, const Eigen::Matrix4d& view_proj, const Viewport& viewport);

  void Render(const Scene& scene, const Camera& camera, const Viewport& viewport,
              const RenderOptions& options);
};

void Renderer::Impl::DrawLabels(const Scene& scene, const Eigen::Matrix4d& view_proj,
                                const Viewport& viewport) {
  if (scene.labels.empty()) return;
  glEnable(GL_BLEND);
  glBlendFuncSeparate(GL_SRC_ALPHA, GL_ONE_MINUS_SRC_ALPHA, GL_ZERO, GL_ONE);
  glActiveTexture(GL_TEXTURE0);
  const Eigen::Vector2f size(viewport.width, viewport.height);
  std::vector<float> quads;
  auto corner = [&](float x, float y, float u, float v, const Eigen::Vector4f& c) {
    quads.insert(quads.end(), {x, y, u, v, c.x(), c.y(), c.z(), c.w()});
  };
  auto rectangle = [&](float x0, float y0, float x1, float y1, float s0, float t0, float s1,
                       float t1, const Eigen::Vector4f& c) {
    corner(x0, y0, s0, t0, c);
    corner(x1, y0, s1, t0, c);
    corner(x0, y1, s0, t1, c);
    corner(x0, y1, s0, t1, c);
    corner(x1, y0, s1, t0, c);
    corner(x1, y1, s1, t1, c);
  };
  auto upload_and_draw = [&]() {
    glBindVertexArray(screen.vao);
    glBindBuffer(GL_ARRAY_BUFFER, screen.vbo);
    glBufferData(GL_ARRAY_BUFFER, static_cast<GLsizeiptr>(quads.size() * sizeof(float)),
                 quads.data(), GL_STREAM_DRAW);
    glDrawArrays(GL_TRIANGLES, 0, static_cast<GLsizei>(quads.size() / 8));
    quads.clear();
  };
  for (const OverlayLabel& label : scene.labels) {
    if (label.text.empty()) continue;
    internal::FontAtlas& font = label.bold ? bold_font : regular_font;
    const internal::FontAtlas::Layout layout = font.LayOut(label.text, label.size_px);
    const float pad = std::round(label.size_px * 0.35f);
    float left = 0, top = 0;
    if (label.anchored_in_world) {
      const Eigen::Vector4d clip = view_proj * label.world.homogeneous();
      if (clip.w() <= 1e-9) continue;
      const float px = static_cast<float>((clip.x() / clip.w() * 0.5 + 0.5) * viewport.width);
      const float py = static_cast<float>((0.5 - clip.y() / clip.w() * 0.5) * viewport.height);
      left = label.centered ? px - layout.width / 2 : px + pad;
      top = py - layout.height - pad * 2.0f - 4.0f;
    } else {
      left = label.centered ? label.screen_px.x() - layout.width / 2 : label.screen_px.x();
      top = label.screen_px.y();
    }
    left = std::round(left);
    top = std::round(top);
    if (label.background) {
      const float w = layout.width + 2 * pad, h = layout.height + pad * 1.2f;
      box.Use();
      box.Set("u_viewport", size);
      box.Set("u_box", Eigen::Vector3f(w / 2, h / 2, std::min(pad, h / 2)));
      const Eigen::Vector4f fill(1.0f, 1.0f, 1.0f, 0.80f);
      rectangle(left - pad, top - pad * 0.6f, left - pad + w, top - pad * 0.6f + h, -w / 2, -h / 2,
                w / 2, h / 2, fill);
      upload_and_draw();
    }
    text.Use();
    text.Set("u_viewport", size);
    text.Set("u_atlas", 0);
    glBindTexture(GL_TEXTURE_2D, layout.texture);
    const Eigen::Vector4f ink(label.color.x(), label.color.y(), label.color.z(), 1.0f);
    for (const internal::GlyphQuad& q : layout.quads) {
      rectangle(left + q.x0, top + q.y0, left + q.x1, top + q.y1, q.s0, q.t0, q.s1, q.t1, ink);
    }
    upload_and_draw();
  }
  glDisable(GL_BLEND);
}

void Renderer::Impl::Render(const Scene& scene, const Camera& camera, const Viewport& viewport,
                            const RenderOptions& options) {
  GLint previous_framebuffer = 0;
  glGetIntegerv(GL_DRAW_FRAMEBUFFER_BINDING, &previous_framebuffer);
  GLint previous_viewport[4] = {0, 0, 0, 0};
  glGetIntegerv(GL_VIEWPORT, previous_viewport);

  EnsureHdr(viewport.width, viewport.height, options.msaa_samples);

  // ---- frame geometry: scene extent, clip planes, grid, lights ----
  const Eigen::AlignedBox3d bounds = scene.Bounds();
  const Eigen::Vector3d center =
      bounds.isEmpty() ? Eigen::Vector3d(0, 0, 0) : Eigen::Vector3d(bounds.center());
  const double radius = bounds.isEmpty() ? 0.1 : std::max(0.5 * bounds.diagonal().norm(), 0.02);
  const double grid_minor = options.grid_spacing > 0 ? options.grid_spacing
                                                     : NiceStep(std::max(radius * 2.0, 0.05) / 8.0);
  const double ground_radius = std::max(radius * 4.0, grid_minor * 8.0);
  const Eigen::Vector3d eye = camera.Eye();
  const double eye_to_center = (eye - center).norm();
  const double far = eye_to_center + ground_radius * 1.05 + radius;
  const double near = std::max(far / 1500.0, 1e-4);
  clip_planes = {near, far};
  const Eigen::Matrix4d view = camera.ViewMatrix();
  const Eigen::Matrix4d projection = camera.ProjectionMatrix(viewport.aspect(), near, far);
  const Eigen::Matrix4d view_proj_d = projection * view;
  const Eigen::Matrix4f view_proj = ToGl(view_proj_d);

  // Lights follow the camera, so every view is lit from the upper left and
  // casts its shadow back and to the right where it reads.
  const Eigen::Vector3d horizontal(std::cos(camera.yaw), std::sin(camera.yaw), 0.0);
  const Eigen::Vector3d key_dir =
      (-0.55 * camera.Right() + 0.45 * horizontal + Eigen::Vector3d(0, 0, 1.05)).normalized();
  const Eigen::Vector3d fill_dir =
      (0.8 * camera.Right() + 0.35 * horizontal + Eigen::Vector3d(0, 0, 0.25)).normalized();

  // ---- shadow pass ----
  const Eigen::AlignedBox3d casters = [&] {
    Eigen::AlignedBox3d box;
    for (const SceneMesh& item : scene.meshes) {
      if (!item.mesh || item.ghost) continue;
      for (const Eigen::Vector3d& v : item.mesh->vertices) box.extend(item.pose * v);
    }
    return box;
  }();
  const bool shadows = options.shadows && !casters.isEmpty();
  Eigen::Matrix4f light_view_proj = Eigen::Matrix4f::Identity();
  float shadow_radius_texels = 1.0f, normal_offset = 0.0f;
  if (shadows) {
    EnsureShadowMap(options.shadow_map_size);
    const Eigen::Vector3d light_center = casters.center();
    const double light_distance = casters.diagonal().norm() * 2.0 + 1.0;
    const Eigen::Matrix4d light_view =
        LookAt(light_center + key_dir * light_distance, light_center, Eigen::Vector3d::UnitZ());
    Eigen::AlignedBox3d light_box;
    for (int i = 0; i < 8; ++i) {
      const Eigen::Vector3d c = casters.corner(static_cast<Eigen::AlignedBox3d::CornerType>(i));
      light_box.extend((light_view * c.homogeneous()).head<3>());
      // Where that corner's shadow falls on the ground.
      if (key_dir.z() > 1e-3 && c.z() > 0) {
        const Eigen::Vector3d on_ground = c - (c.z() / key_dir.z()) * key_dir;
        light_box.extend((light_view * on_ground.homogeneous()).head<3>());
      }
    }
    const double pad = 0.02 * casters.diagonal().norm() + 0.002;
    const Eigen::Vector3d lo = light_box.min().array() - pad, hi = light_box.max().array() + pad;
    const Eigen::Matrix4d light_projection =
        Ortho(lo.x(), hi.x(), lo.y(), hi.y(), -hi.z(), -lo.z());
    light_view_proj = ToGl(light_projection * light_view);
    const double texel_world = std::max(hi.x() - lo.x(), hi.y() - lo.y()) / shadow_size;
    const double softness = std::clamp(radius * 0.03, 0.0015, 0.05);  // penumbra, m
    shadow_radius_texels = static_cast<float>(std::clamp(softness / texel_world, 1.0, 10.0));
    normal_offset = static_cast<float>(texel_world * 3.0);

    glBindFramebuffer(GL_FRAMEBUFFER, shadow_framebuffer);
    glViewport(0, 0, shadow_size, shadow_size);
    glClearDepth(1.0);
    glClear(GL_DEPTH_BUFFER_BIT);
    glEnable(GL_DEPTH_TEST);
    glDepthFunc(GL_LEQUAL);
    glDepthMask(GL_TRUE);
    glEnable(GL_POLYGON_OFFSET_FILL);
    glPolygonOffset(2.0f, 4.0f);
    shadow.Use();
    shadow.Set("u_light_view_proj", light_view_proj);
    for (const SceneMesh& item : scene.meshes) {
      if (!item.mesh || item.ghost || item.mesh->empty()) continue;
      GpuMesh& gpu = MeshFor(item.mesh);
      shadow.Set("u_model", Eigen::Matrix4f(item.pose.matrix().cast<float>()));
      glBindVertexArray(gpu.arrays.vao);
      glDrawElements(GL_TRIANGLES, gpu.index_count, GL_UNSIGNED_INT, nullptr);
    }
    glDisable(GL_POLYGON_OFFSET_FILL);
  }

  // ---- main pass, linear light, multisampled ----
  glBindFramebuffer(GL_FRAMEBUFFER, hdr_framebuffer);
  glViewport(0, 0, viewport.width, viewport.height);
  glClearDepth(1.0);
  glClearStencil(0);
  glClear(GL_DEPTH_BUFFER_BIT | GL_STENCIL_BUFFER_BIT | GL_COLOR_BUFFER_BIT);
  glDisable(GL_CULL_FACE);
  glDisable(GL_BLEND);
  glDisable(GL_SCISSOR_TEST);
  glDisable(GL_STENCIL_TEST);
  const Eigen::Vector2f zero_origin(0.0f, 0.0f);

  auto set_shadow_uniforms = [&](const Program& program) {
    program.Set("u_shadows", shadows ? 1 : 0);
    program.Set("u_light_view_proj", light_view_proj);
    program.Set("u_shadow_texel", shadows ? 1.0f / shadow_size : 0.0f);
    program.Set("u_shadow_radius", shadow_radius_texels);
    program.Set("u_normal_offset", normal_offset);
    program.Set("u_shadow_map", 1);
  };
  glActiveTexture(GL_TEXTURE1);
  glBindTexture(GL_TEXTURE_2D, shadows ? shadow_texture : 0);
  glActiveTexture(GL_TEXTURE0);

  glEnable(GL_DEPTH_TEST);
  glDepthFunc(GL_LEQUAL);
  glDepthMask(GL_TRUE);

  // Opaque stones.
  mesh.Use();
  SetLights(mesh, camera, key_dir, fill_dir, viewport, options, zero_origin);
  set_shadow_uniforms(mesh);
  mesh.Set("u_view_proj", view_proj);
  mesh.Set("u_selection_color", options.selection_color);
  auto draw_mesh = [&](const SceneMesh& item, GpuMesh& gpu) {
    mesh.Set("u_model", Eigen::Matrix4f(item.pose.matrix().cast<float>()));
    mesh.Set("u_normal_matrix", Eigen::Matrix3f(item.pose.linear().cast<float>()));
    mesh.Set("u_base_color", item.color);
    const bool vertex_colors = item.use_vertex_colors && gpu.has_colors;
    mesh.Set("u_use_vertex_color", vertex_colors ? 1 : 0);
    mesh.Set("u_stone_texture", item.stone_texture && !vertex_colors ? 1 : 0);
    mesh.Set("u_ghost", item.ghost ? 1 : 0);
    mesh.Set("u_ghost_opacity", 0.30f);
    mesh.Set("u_selected", item.selected ? 1 : 0);
    glBindVertexArray(gpu.arrays.vao);
    glDrawElements(GL_TRIANGLES, gpu.index_count, GL_UNSIGNED_INT, nullptr);
  };
  for (const SceneMesh& item : scene.meshes) {
    if (!item.mesh || item.ghost || item.mesh->empty()) continue;
    draw_mesh(item, MeshFor(item.mesh));
  }

  // Ground, seen from above only; after the stones, so the depth test spares
  // the fragments they cover.
  if (options.ground && eye.z() > 1e-6) {
    ground.Use();
    SetLights(ground, camera, key_dir, fill_dir, viewport, options, zero_origin);
    set_shadow_uniforms(ground);
    ground.Set("u_view_proj", view_proj);
    ground.Set("u_ground_color", options.ground_color);
    ground.Set("u_grid", options.grid ? 1 : 0);
    ground.Set("u_grid_minor", static_cast<float>(grid_minor));
    ground.Set("u_center", Eigen::Vector2f(center.head<2>().cast<float>()));
    ground.Set("u_radius", static_cast<float>(ground_radius));
    const float cx = static_cast<float>(center.x()), cy = static_cast<float>(center.y());
    const float r = static_cast<float>(ground_radius);
    const float quad[] = {cx - r, cy - r, cx + r, cy - r, cx - r, cy + r,
                          cx - r, cy + r, cx + r, cy - r, cx + r, cy + r};
    glBindVertexArray(ground_quad.vao);
    glBindBuffer(GL_ARRAY_BUFFER, ground_quad.vbo);
    glBufferData(GL_ARRAY_BUFFER, sizeof quad, quad, GL_STREAM_DRAW);
    glDrawArrays(GL_TRIANGLES, 0, 6);
  }

  // Background last among the opaque passes, at the far plane: the depth
  // test leaves only the pixels nothing covered (a full-screen pass saved).
  glDepthMask(GL_FALSE);
  background.Use();
  SetLights(background, camera, key_dir, fill_dir, viewport, options, zero_origin);
  glBindVertexArray(empty_vao);
  glDrawArrays(GL_TRIANGLES, 0, 3);
  glDepthMask(GL_TRUE);

  // Ghosts: each one's depth first, then its colour over itself only, so a
  // ghost shows its front surface once instead of a muddle of layers.
  glEnable(GL_BLEND);
  glBlendFuncSeparate(GL_SRC_ALPHA, GL_ONE_MINUS_SRC_ALPHA, GL_ONE, GL_ONE_MINUS_SRC_ALPHA);
  mesh.Use();
  for (const SceneMesh& item : scene.meshes) {
    if (!item.mesh || !item.ghost || item.mesh->empty()) continue;
    GpuMesh& gpu = MeshFor(item.mesh);
    glColorMask(GL_FALSE, GL_FALSE, GL_FALSE, GL_FALSE);
    draw_mesh(item, gpu);
    glColorMask(GL_TRUE, GL_TRUE, GL_TRUE, GL_TRUE);
    glDepthMask(GL_FALSE);
    draw_mesh(item, gpu);
    glDepthMask(GL_TRUE);
  }

  // Outlines of selected stones (thick, selection colour) and ghosts (thin,
  // their own colour): mark every outlined silhouette in the stencil, then
  // draw the meshes pushed out along their normals where the stencil is clear.
  const bool any_outlined =
      std::any_of(scene.meshes.begin(), scene.meshes.end(),
                  [](const SceneMesh& m) { return m.mesh && (m.selected || m.ghost); });
  if (any_outlined) {
    glEnable(GL_STENCIL_TEST);
    glDisable(GL_DEPTH_TEST);
    glDepthMask(GL_FALSE);
    outline.Use();
    outline.Set("u_view_proj", view_proj);
    outline.Set("u_viewport", Eigen::Vector2f(viewport.width, viewport.height));
    for (int pass = 0; pass < 2; ++pass) {
      if (pass == 0) {
        glColorMask(GL_FALSE, GL_FALSE, GL_FALSE, GL_FALSE);
        glStencilFunc(GL_ALWAYS, 1, 0xFF);
        glStencilOp(GL_KEEP, GL_KEEP, GL_REPLACE);
        outline.Set("u_width_px", 0.0f);
      } else {
        glColorMask(GL_TRUE, GL_TRUE, GL_TRUE, GL_TRUE);
        glStencilFunc(GL_NOTEQUAL, 1, 0xFF);
        glStencilOp(GL_KEEP, GL_KEEP, GL_KEEP);
      }
      for (const SceneMesh& item : scene.meshes) {
        if (!item.mesh || !(item.selected || item.ghost) || item.mesh->empty()) continue;
        if (pass == 1) {
          outline.Set("u_width_px", item.selected ? 3.0f : 1.5f);
          outline.Set("u_color", item.selected ? WithAlpha(options.selection_color * 1.2f, 1.0f)
                                               : WithAlpha(item.color * 0.8f, 0.85f));
        }
        GpuMesh& gpu = MeshFor(item.mesh);
        outline.Set("u_model", Eigen::Matrix4f(item.pose.matrix().cast<float>()));
        outline.Set("u_normal_matrix", Eigen::Matrix3f(item.pose.linear().cast<float>()));
        glBindVertexArray(gpu.arrays.vao);
        glDrawElements(GL_TRIANGLES, gpu.index_count, GL_UNSIGNED_INT, nullptr);
      }
    }
    glDisable(GL_STENCIL_TEST);
    glEnable(GL_DEPTH_TEST);
  }

  // Axes at the origin, hidden where stones cover them.
  glDepthMask(GL_FALSE);
  if (options.axes) {
    LineBatch axes;
    const double length = std::max(grid_minor * 1.5, radius * 0.25);
    const Eigen::Vector3d o = Eigen::Vector3d::Zero();
    axes.Segment(o, Eigen::Vector3d(length, 0, 0), {0.80f, 0.06f, 0.05f, 1.0f}, 2.5f, true, false);
    axes.Segment(o, Eigen::Vector3d(0, length, 0), {0.10f, 0.55f, 0.08f, 1.0f}, 2.5f, true, false);
    axes.Segment(o, Eigen::Vector3d(0, 0, length), {0.06f, 0.20f, 0.85f, 1.0f}, 2.5f, true, false);
    DrawLines(axes, view_proj, viewport, 1.0f, 0.0004f);
  }

  // Overlays: once faintly where stones hide them (x-ray), once fully where seen.
  LineBatch fills, outlines;
  for (const OverlayPolygon& polygon : scene.polygons) {
    const size_t n = polygon.points.size();
    if (n < 3) continue;
    if (polygon.fill_opacity > 0) {
      const Eigen::Vector4f c =
          WithAlpha(polygon.color, std::clamp(polygon.fill_opacity, 0.0f, 1.0f));
      for (size_t i = 1; i + 1 < n; ++i) {
        fills.Triangle(polygon.points[0], polygon.points[i], polygon.points[i + 1], c);
      }
    }
    for (size_t i = 0; i < n; ++i) {
      outlines.Segment(polygon.points[i], polygon.points[(i + 1) % n],
                       WithAlpha(polygon.color, 1.0f), polygon.line_width_px, false, false);
    }
  }
  for (const OverlaySegment& segment : scene.segments) {
    outlines.Segment(segment.a, segment.b, WithAlpha(segment.color, 1.0f), segment.width_px,
                     segment.arrow, segment.dashed);
  }
  std::vector<float> marker_data;
  for (const OverlayMarker& m : scene.markers) {
    const float style = m.style == MarkerStyle::kCenterOfMass ? 1.0f
                        : m.style == MarkerStyle::kRing       ? 2.0f
                                                              : 0.0f;
    const float corners[6][2] = {{-1, -1}, {1, -1}, {-1, 1}, {-1, 1}, {1, -1}, {1, 1}};
    for (const auto& c : corners) {
      marker_data.insert(marker_data.end(),
                         {static_cast<float>(m.position.x()), static_cast<float>(m.position.y()),
                          static_cast<float>(m.position.z()), c[0], c[1], m.color.x(), m.color.y(),
                          m.color.z(), 1.0f, std::max(m.radius_px, 1.0f), style});
    }
  }
  const float hidden = std::clamp(options.hidden_overlay_opacity, 0.0f, 1.0f);
  for (int pass = 0; pass < 2; ++pass) {
    if (pass == 0 && hidden <= 0.0f) continue;
    glDepthFunc(pass == 0 ? GL_GREATER : GL_LEQUAL);
    const float opacity = pass == 0 ? hidden : 1.0f;
    DrawLines(fills, view_proj, viewport, opacity, 0.0008f);
    DrawLines(outlines, view_proj, viewport, opacity, 0.0008f);
    DrawMarkers(marker_data, view_proj, viewport, opacity);
  }
  glDepthFunc(GL_LEQUAL);
  glDepthMask(GL_TRUE);
  glDisable(GL_DEPTH_TEST);
  glDisable(GL_BLEND);

  // ---- resolve the samples, then convert to sRGB into the caller's target ----
  glBindFramebuffer(GL_READ_FRAMEBUFFER, hdr_framebuffer);
  glBindFramebuffer(GL_DRAW_FRAMEBUFFER, resolve_framebuffer);
  glBlitFramebuffer(0, 0, viewport.width, viewport.height, 0, 0, viewport.width, viewport.height,
                    GL_COLOR_BUFFER_BIT, GL_NEAREST);
  glBindFramebuffer(GL_FRAMEBUFFER, static_cast<GLuint>(previous_framebuffer));
  glViewport(viewport.x, viewport.y, viewport.width, viewport.height);
  composite.Use();
  composite.Set("u_viewport", Eigen::Vector2f(viewport.width, viewport.height));
  composite.Set("u_viewport_origin", Eigen::Vector2f(viewport.x, viewport.y));
  composite.Set("u_exposure", options.exposure);
  composite.Set("u_hdr", 0);
  glActiveTexture(GL_TEXTURE0);
  glBindTexture(GL_TEXTURE_2D, resolve_texture);
  glBindVertexArray(empty_vao);
  glDrawArrays(GL_TRIANGLES, 0, 3);

  DrawLabels(scene, view_proj_d, viewport);

  glBindVertexArray(0);
  glUseProgram(0);
  glViewport(previous_viewport[0], previous_viewport[1], previous_viewport[2],
             previous_viewport[3]);
  // Forget meshes whose owners are gone.
  for (auto it = meshes.begin(); it != meshes.end();) {
    it = it->second->source.expired() ? meshes.erase(it) : std::next(it);
  }
  internal::CheckGl("Renderer::Render");
}

Renderer::Renderer() : impl_(std::make_unique<Impl>()) {}

Renderer::~Renderer() = default;

void Renderer::Render(const Scene& scene, const Camera& camera, const Viewport& viewport,
                      const RenderOptions& options) {
  if (viewport.width <= 0 || viewport.height <= 0) {
    throw std::invalid_argument("Renderer: viewport must be positive, got " +
                                std::to_string(viewport.width) + "x" +
                                std::to_string(viewport.height));
  }
  impl_->Render(scene, camera, viewport, options);
}

void Renderer::ReleaseUnusedMeshes() {
  for (auto it = impl_->meshes.begin(); it != impl_->meshes.end();) {
    if (!it->second->used) {
      it = impl_->meshes.erase(it);
    } else {
      it->second->used = false;
      ++it;
    }
  }
}

Eigen::Vector2d Renderer::last_clip_planes() const {
  return impl_->clip_planes;
}

}  // namespace cairn::render
