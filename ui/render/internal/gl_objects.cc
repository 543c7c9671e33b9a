#include "ui/render/internal/gl_objects.h"

#include <cstdint>
#include <cstdio>
#include <vector>

#include "engine/core/error.h"

namespace cairn::render::internal {

namespace {

std::string ShaderLog(GLuint shader) {
  GLint length = 0;
  glGetShaderiv(shader, GL_INFO_LOG_LENGTH, &length);
  std::string log(static_cast<size_t>(length > 0 ? length : 1), '\0');
  glGetShaderInfoLog(shader, length, nullptr, log.data());
  return log.c_str();
}

std::string ProgramLog(GLuint program) {
  GLint length = 0;
  glGetProgramiv(program, GL_INFO_LOG_LENGTH, &length);
  std::string log(static_cast<size_t>(length > 0 ? length : 1), '\0');
  glGetProgramInfoLog(program, length, nullptr, log.data());
  return log.c_str();
}

GLuint Compile(const std::string& name, GLenum stage, const char* source) {
  GLuint shader = glCreateShader(stage);
  glShaderSource(shader, 1, &source, nullptr);
  glCompileShader(shader);
  GLint ok = GL_FALSE;
  glGetShaderiv(shader, GL_COMPILE_STATUS, &ok);
  if (ok != GL_TRUE) {
    const std::string log = ShaderLog(shader);
    glDeleteShader(shader);
    throw EnvironmentError("OpenGL: the " + name +
                           (stage == GL_VERTEX_SHADER ? " vertex" : " fragment") +
                           " shader does not compile: " + log);
  }
  return shader;
}

}  // namespace

Program::Program(const std::string& name, const char* vertex_source, const char* fragment_source) {
  const GLuint vertex = Compile(name, GL_VERTEX_SHADER, vertex_source);
  GLuint fragment = 0;
  try {
    fragment = Compile(name, GL_FRAGMENT_SHADER, fragment_source);
  } catch (...) {
    glDeleteShader(vertex);
    throw;
  }
  id_ = glCreateProgram();
  glAttachShader(id_, vertex);
  glAttachShader(id_, fragment);
  glLinkProgram(id_);
  glDeleteShader(vertex);
  glDeleteShader(fragment);
  GLint ok = GL_FALSE;
  glGetProgramiv(id_, GL_LINK_STATUS, &ok);
  if (ok != GL_TRUE) {
    const std::string log = ProgramLog(id_);
    glDeleteProgram(id_);
    throw EnvironmentError("OpenGL: the " + name + " shader program does not link: " + log);
  }
}

Program::~Program() {
  glDeleteProgram(id_);
}

VertexArray::VertexArray() {
  glGenVertexArrays(1, &vao);
  glGenBuffers(1, &vbo);
}

VertexArray::~VertexArray() {
  glDeleteVertexArrays(1, &vao);
  glDeleteBuffers(1, &vbo);
  if (ibo != 0) glDeleteBuffers(1, &ibo);
}

void VertexArray::Attribute(GLuint index, int components, int stride_floats,
                            int offset_floats) const {
  glBindVertexArray(vao);
  glBindBuffer(GL_ARRAY_BUFFER, vbo);
  glEnableVertexAttribArray(index);
  glVertexAttribPointer(
      index, components, GL_FLOAT, GL_FALSE, stride_floats * static_cast<GLsizei>(sizeof(float)),
      reinterpret_cast<const void*>(static_cast<std::uintptr_t>(offset_floats * sizeof(float))));
}

void CheckGl(const char* where) {
  const GLenum error = glGetError();
  if (error != GL_NO_ERROR) {
    char code[16];
    std::snprintf(code, sizeof code, "0x%04x", error);
    throw EnvironmentError(std::string("OpenGL: error ") + code + " in " + where);
  }
}

}  // namespace cairn::render::internal
