#pragma once
// Small RAII helpers over OpenGL 3.3 core objects, for the renderer's own use.
// Every function needs the owning context current.

#include <GL/gl.h>
#include <GL/glext.h>

#include <Eigen/Core>
#include <string>

namespace cairn::render::internal {

/// A linked shader program. Construction compiles and links.
class Program {
 public:
  /// @throws cairn::EnvironmentError with the driver's log, naming `name`.
  Program(const std::string& name, const char* vertex_source, const char* fragment_source);
  ~Program();
  Program(const Program&) = delete;
  Program& operator=(const Program&) = delete;

  void Use() const { glUseProgram(id_); }
  GLint Uniform(const char* name) const { return glGetUniformLocation(id_, name); }

  void Set(const char* name, int value) const { glUniform1i(Uniform(name), value); }
  void Set(const char* name, float value) const { glUniform1f(Uniform(name), value); }
  void Set(const char* name, const Eigen::Vector2f& v) const {
    glUniform2f(Uniform(name), v.x(), v.y());
  }
  void Set(const char* name, const Eigen::Vector3f& v) const {
    glUniform3f(Uniform(name), v.x(), v.y(), v.z());
  }
  void Set(const char* name, const Eigen::Vector4f& v) const {
    glUniform4f(Uniform(name), v.x(), v.y(), v.z(), v.w());
  }
  void Set(const char* name, const Eigen::Matrix4f& m) const {
    glUniformMatrix4fv(Uniform(name), 1, GL_FALSE, m.data());
  }
  void Set(const char* name, const Eigen::Matrix3f& m) const {
    glUniformMatrix3fv(Uniform(name), 1, GL_FALSE, m.data());
  }

 private:
  GLuint id_ = 0;
};

/// A vertex array with one interleaved float vertex buffer and an optional
/// index buffer.
struct VertexArray {
  GLuint vao = 0, vbo = 0, ibo = 0;
  VertexArray();
  ~VertexArray();
  VertexArray(const VertexArray&) = delete;
  VertexArray& operator=(const VertexArray&) = delete;
  /// Declares float attribute `index` of `components` floats at `offset_floats`
  /// in a vertex of `stride_floats` floats. Binds vao and vbo.
  void Attribute(GLuint index, int components, int stride_floats, int offset_floats) const;
};

/// Throws cairn::EnvironmentError naming `where` when glGetError reports one.
void CheckGl(const char* where);

}  // namespace cairn::render::internal
