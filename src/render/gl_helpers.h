// Small OpenGL helpers of the renderer: building programs from GLSL parts,
// uploading buffers that grow, setting uniforms. Internal to src/render, the
// only code that sees GL; include this instead of the GL headers, so every
// file gets them with the same prototypes macro.
#pragma once

#define GL_GLEXT_PROTOTYPES 1
#include <GL/osmesa.h>
#include <GL/glext.h>

#include <Eigen/Core>

#include <cstddef>
#include <initializer_list>
#include <string>

namespace sculpt {

/// Compiles one shader of `type` from `source`; throws RenderError naming
/// `name` with the compiler's log when it does not compile.
GLuint compile_shader(GLenum type, const std::string& source, const char* name);

/// Links a program from vertex and fragment parts (each joined in order after
/// "#version 330 core"); throws RenderError naming `name` with the log.
GLuint link_program(const char* name, std::initializer_list<const char*> vs_parts,
                    std::initializer_list<const char*> fs_parts);

/// Uploads `bytes` to the buffer bound at `target`, reallocating its storage
/// (to at least 1.5x) only when it grows; `capacity` is the storage, bytes.
void upload(GLenum target, std::size_t& capacity, const void* data, std::size_t bytes);

/// Sets the mat4 uniform `name` of `prog` (column-major, as Eigen stores it).
void set_mat4(GLuint prog, const char* name, const Eigen::Matrix4f& m);
/// Sets the vec3 uniform `name` of `prog`.
void set_vec3(GLuint prog, const char* name, const Eigen::Vector3f& v);
/// Sets the float uniform `name` of `prog`.
void set_float(GLuint prog, const char* name, float v);

}  // namespace sculpt
