// OpenGL helpers of the renderer (gl_helpers.h).
#include "gl_helpers.h"

#include <sculpt/errors.h>

#include <algorithm>

namespace sculpt {

GLuint compile_shader(GLenum type, const std::string& source, const char* name) {
  const GLuint s = glCreateShader(type);
  const char* text = source.c_str();
  glShaderSource(s, 1, &text, nullptr);
  glCompileShader(s);
  GLint ok = 0;
  glGetShaderiv(s, GL_COMPILE_STATUS, &ok);
  if (!ok) {
    char log[4096];
    glGetShaderInfoLog(s, sizeof log, nullptr, log);
    glDeleteShader(s);
    throw RenderError(std::string("shader '") + name + "' does not compile: " + log);
  }
  return s;
}

GLuint link_program(const char* name, std::initializer_list<const char*> vs_parts,
                    std::initializer_list<const char*> fs_parts) {
  std::string vs = "#version 330 core\n", fs = "#version 330 core\n";
  for (const char* p : vs_parts) vs += p;
  for (const char* p : fs_parts) fs += p;
  const GLuint v = compile_shader(GL_VERTEX_SHADER, vs, name);
  const GLuint f = compile_shader(GL_FRAGMENT_SHADER, fs, name);
  const GLuint prog = glCreateProgram();
  glAttachShader(prog, v);
  glAttachShader(prog, f);
  glLinkProgram(prog);
  glDeleteShader(v);
  glDeleteShader(f);
  GLint ok = 0;
  glGetProgramiv(prog, GL_LINK_STATUS, &ok);
  if (!ok) {
    char log[4096];
    glGetProgramInfoLog(prog, sizeof log, nullptr, log);
    glDeleteProgram(prog);
    throw RenderError(std::string("program '") + name + "' does not link: " + log);
  }
  return prog;
}

// Uploads `bytes` to the buffer bound at `target`, reallocating its storage
// only when it grows: a fresh allocation each frame costs page faults.
void upload(GLenum target, std::size_t& capacity, const void* data, std::size_t bytes) {
  if (bytes > capacity) {
    capacity = std::max(bytes, capacity + capacity / 2);
    glBufferData(target, static_cast<GLsizeiptr>(capacity), nullptr, GL_DYNAMIC_DRAW);
  }
  if (bytes > 0) glBufferSubData(target, 0, static_cast<GLsizeiptr>(bytes), data);
}

void set_mat4(GLuint prog, const char* name, const Eigen::Matrix4f& m) {
  glUniformMatrix4fv(glGetUniformLocation(prog, name), 1, GL_FALSE, m.data());  // column-major
}
void set_vec3(GLuint prog, const char* name, const Eigen::Vector3f& v) {
  glUniform3f(glGetUniformLocation(prog, name), v.x(), v.y(), v.z());
}
void set_float(GLuint prog, const char* name, float v) {
  glUniform1f(glGetUniformLocation(prog, name), v);
}

}  // namespace sculpt
