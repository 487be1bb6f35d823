// The OSMesa renderer: one core-profile GL context drawing into a buffer in
// memory (row 0 at the top), with the programs that draw a DrawScene.
//
// Why it is drawn this way (llvmpipe, a software rasteriser on 2 cores, is
// limited by fill rate, not by triangles):
// - Spheres are screen-space impostors: one camera-facing quad per sphere,
//   instanced, that bounds the sphere's perspective outline exactly; the
//   fragment shader intersects the eye ray with the sphere, shades it and
//   writes its true depth, so overlapping spheres meet on curves.
// - Opaque geometry goes first (boxes, then spheres), the ground after it:
//   the ground's shader does not write depth, so fragments of the ground that
//   are hidden are rejected before shading. Shadows come last on the ground,
//   as blob shadows straight down blended with GL_MIN, so overlapping shadows
//   do not darken twice.
// - Colours are linear; shaders encode sRGB at the end.
// - The overlay text uses stb_easy_font (public domain, Debian libstb-dev):
//   glyphs as quads, no texture.
#include "gl_helpers.h"
#include "shaders.h"

#include <sculpt/renderer.h>
#include <sculpt/statistics.h>

#include <stb_easy_font.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <cstdio>
#include <cstring>
#include <limits>
#include <string>
#include <vector>

namespace sculpt {

void PassTimeTable::add(const std::vector<RenderPassTime>& frame) {
  for (const RenderPassTime& p : frame) {
    auto at = std::find(m_names.begin(), m_names.end(), p.pass);
    if (at == m_names.end()) {
      m_names.emplace_back(p.pass);
      m_ms.emplace_back();
      at = m_names.end() - 1;
    }
    m_ms[static_cast<std::size_t>(at - m_names.begin())].push_back(p.ms);
  }
}

void PassTimeTable::print(std::FILE* out, const char* first, const char* between) const {
  for (std::size_t k = 0; k < m_names.size(); ++k) {
    std::fprintf(out, "%s%s %.2f (%zu)", k ? between : first, m_names[k].c_str(), median(m_ms[k]), m_ms[k].size());
  }
}
namespace {

// Texels along each side of the shadow texture over the ground square.
constexpr int kShadowSize = 512;
// Texels along each side of the tools' shadow map (also over the ground square).
constexpr int kToolShadowSize = 512;
// Pixels along each side of the tiles a kept picture is restored in under the overlay.
constexpr int kOverlayTile = 32;

// Vertex of boxes and meshes: 28 bytes.
struct TriVertex {
  float pos[3];
  float normal[3];
  std::uint8_t color[4];
};

// Vertex of the overlay: 12 bytes.
struct OverlayVertex {
  float pos[2];
  std::uint8_t color[4];
};

std::uint8_t to8(float v) {
  return static_cast<std::uint8_t>(std::lround(std::clamp(v, 0.0f, 1.0f) * 255.0f));
}

// The box's twelve triangles; with underside_only, only those of the faces
// that look down (the tools' shadow map).
void append_box(const DrawBox& box, std::vector<TriVertex>& out, bool underside_only = false) {
  const std::uint8_t c[4] = {to8(box.color.x()), to8(box.color.y()), to8(box.color.z()), 255};
  for (int axis = 0; axis < 3; ++axis) {
    for (int sign = -1; sign <= 1; sign += 2) {
      const Eigen::Vector3f n = box.axes.col(axis) * static_cast<float>(sign);
      if (underside_only && !(n.z() < -1e-4f)) continue;
      const Eigen::Vector3f a = box.axes.col((axis + 1) % 3) * box.half_extent[(axis + 1) % 3];
      const Eigen::Vector3f b = box.axes.col((axis + 2) % 3) * box.half_extent[(axis + 2) % 3];
      const Eigen::Vector3f mid = box.center + n * box.half_extent[axis];
      // (a, b, n) is right-handed: corners in this order turn counter-clockwise
      // seen from outside on the + face; swap for the - face.
      Eigen::Vector3f q[4] = {mid - a - b, mid + a - b, mid + a + b, mid - a + b};
      if (sign < 0) std::swap(q[1], q[3]);
      const int order[6] = {0, 1, 2, 0, 2, 3};
      for (int k : order) {
        TriVertex v;
        std::memcpy(v.pos, q[k].data(), sizeof v.pos);
        std::memcpy(v.normal, n.data(), sizeof v.normal);
        std::memcpy(v.color, c, sizeof v.color);
        out.push_back(v);
      }
    }
  }
}

// The mesh's triangles, each into `shaded` when `in_shadow(lo, hi)` says its
// bounding box may be under a tool, else into `out`.
template <class InShadow>
void append_mesh(const DrawMesh& mesh, std::vector<TriVertex>& out, std::vector<TriVertex>& shaded,
                 const InShadow& in_shadow) {
  const std::uint8_t c[4] = {to8(mesh.color.x()), to8(mesh.color.y()), to8(mesh.color.z()), 255};
  for (std::size_t t = 0; t + 2 < mesh.indices.size(); t += 3) {
    Eigen::Vector3f lo = Eigen::Vector3f::Constant(1e30f), hi = Eigen::Vector3f::Constant(-1e30f);
    for (int k = 0; k < 3; ++k) {
      const std::uint32_t i = mesh.indices[t + static_cast<std::size_t>(k)];
      if (i >= mesh.positions.size()) continue;
      lo = lo.cwiseMin(mesh.positions[i]);
      hi = hi.cwiseMax(mesh.positions[i]);
    }
    std::vector<TriVertex>& into = in_shadow(lo, hi) ? shaded : out;
    for (int k = 0; k < 3; ++k) {
      const std::uint32_t i = mesh.indices[t + static_cast<std::size_t>(k)];
      if (i >= mesh.positions.size()) continue;
      TriVertex v;
      std::memcpy(v.pos, mesh.positions[i].data(), sizeof v.pos);
      const Eigen::Vector3f n = i < mesh.normals.size() ? mesh.normals[i] : Eigen::Vector3f::UnitZ();
      std::memcpy(v.normal, n.data(), sizeof v.normal);
      std::memcpy(v.color, c, sizeof v.color);
      into.push_back(v);
    }
  }
}

void append_rect(float x0, float y0, float x1, float y1, const std::uint8_t c[4],
                 std::vector<OverlayVertex>& out) {
  const float p[6][2] = {{x0, y0}, {x1, y0}, {x1, y1}, {x0, y0}, {x1, y1}, {x0, y1}};
  for (const auto& q : p) {
    OverlayVertex v{{q[0], q[1]}, {c[0], c[1], c[2], c[3]}};
    out.push_back(v);
  }
}

// Clears the bound framebuffer's colour to `color` and its depth to the far
// plane, and sets up for opaque drawing: depth test (less), depth writes, no
// blending.
void clear_for_opaque(const Eigen::Vector4f& color) {
  glClearColor(color.x(), color.y(), color.z(), color.w());
  glClearDepth(1.0);
  glDepthMask(GL_TRUE);
  glClear(GL_COLOR_BUFFER_BIT | GL_DEPTH_BUFFER_BIT);
  glEnable(GL_DEPTH_TEST);
  glDepthFunc(GL_LESS);
  glDisable(GL_BLEND);
}

// A size x size RGBA8 texture drawn into and sampled with linear filtering,
// clamped at its edges (the shadow maps); left bound.
GLuint make_shadow_texture(int size) {
  GLuint texture = 0;
  glGenTextures(1, &texture);
  glBindTexture(GL_TEXTURE_2D, texture);
  glTexImage2D(GL_TEXTURE_2D, 0, GL_RGBA8, size, size, 0, GL_RGBA, GL_UNSIGNED_BYTE, nullptr);
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_LINEAR);
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_LINEAR);
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_S, GL_CLAMP_TO_EDGE);
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_T, GL_CLAMP_TO_EDGE);
  return texture;
}

// Appends the bytes of `v` to a cache key.
template <class T>
void put(std::vector<unsigned char>& key, const T& v) {
  const unsigned char* p = reinterpret_cast<const unsigned char*>(&v);
  key.insert(key.end(), p, p + sizeof(T));
}
void put_bytes(std::vector<unsigned char>& key, const void* data, std::size_t bytes) {
  const unsigned char* p = static_cast<const unsigned char*>(data);
  key.insert(key.end(), p, p + bytes);
}
void put_box_shape(std::vector<unsigned char>& key, const DrawBox& b) {
  put_bytes(key, b.center.data(), sizeof(float) * 3);
  put_bytes(key, b.axes.data(), sizeof(float) * 9);
  put_bytes(key, b.half_extent.data(), sizeof(float) * 3);
}
void put_ground(std::vector<unsigned char>& key, const DrawGround& g) {
  put(key, g.enabled);
  put(key, g.z);
  put(key, g.center.x());
  put(key, g.center.y());
  put(key, g.half_size);
  put(key, g.grid_step);
  put(key, g.shadows);
}
// The meshes' versions; false when one is 0 (not reusable).
bool put_mesh_versions(std::vector<unsigned char>& key, const std::vector<DrawMesh>& meshes) {
  put(key, meshes.size());
  for (const DrawMesh& m : meshes) {
    if (m.version == 0) return false;
    put(key, m.version);
  }
  return true;
}

// Copies texels x0..x1-1, y0..y1-1 of texture `from` into the same texels of
// `to` (same format): llvmpipe copies the memory, where a blit between
// framebuffers would draw a textured quad.
void copy_texels(GLuint from, GLuint to, int x0, int y0, int x1, int y1) {
  glCopyImageSubData(from, GL_TEXTURE_2D, 0, x0, y0, 0, to, GL_TEXTURE_2D, 0, x0, y0, 0, x1 - x0, y1 - y0, 1);
}

}  // namespace

std::string parse_image_size(const std::string& text, int& width, int& height) {
  const std::size_t x = text.find_first_of("xX");
  const auto all_digits = [](const std::string& s) {
    return !s.empty() && s.size() <= 9 &&
           std::all_of(s.begin(), s.end(), [](char ch) { return ch >= '0' && ch <= '9'; });
  };
  if (x == std::string::npos || !all_digits(text.substr(0, x)) || !all_digits(text.substr(x + 1))) {
    return "expected WIDTHxHEIGHT in pixels such as 1280x720, got '" + text + "'";
  }
  const long w = std::stol(text.substr(0, x)), h = std::stol(text.substr(x + 1));
  if (w < 1 || h < 1 || w > kMaxImageSize || h > kMaxImageSize) {
    return "image size " + text + " is out of range: width and height must be 1.." +
           std::to_string(kMaxImageSize);
  }
  width = static_cast<int>(w);
  height = static_cast<int>(h);
  return {};
}

struct Renderer::Impl {
  OSMesaContext context = nullptr;
  Image image;
  GLuint vao = 0;
  GLuint sphere_vbo = 0, tri_vbo = 0, line_vbo = 0, overlay_vbo = 0;
  std::size_t sphere_capacity = 0, tri_capacity = 0, line_capacity = 0, overlay_capacity = 0;
  GLuint shadow_texture = 0, shadow_fbo = 0;
  GLuint tool_texture = 0, tool_depth = 0, tool_fbo = 0, tool_vbo = 0;  // the tools' shadow map
  std::size_t tool_capacity = 0;
  std::vector<TriVertex> tool_tris;  // the boxes' undersides
  std::vector<TriVertex> plain_tris;  // triangles no tool is over (tris holds those that may be under one first)
  struct Footprint {
    float x0, y0, x1, y1, top;  // a tool's (x, y) box, grown by its shadow's soft edge; its top's z
  };
  std::vector<Footprint> footprints;
  GLuint quad_ibo = 0;               // 6 indices per sphere quad
  std::size_t quad_ibo_spheres = 0;  // spheres the index buffer holds
  std::vector<DrawSphere> quads;     // each sphere four times, one per corner
  std::vector<std::uint32_t> quad_indices;
  // *_tool_prog: the same with the tools' shadows (TOOL_SHADOWS).
  GLuint sphere_tool_prog = 0, tri_tool_prog = 0, tool_map_prog = 0;
  GLuint sphere_prog = 0, tri_prog = 0, ground_prog = 0, sphere_shadow_prog = 0,
         tri_shadow_prog = 0, line_prog = 0, overlay_prog = 0, resolve_prog = 0, edge_detect_prog = 0, edge_prog = 0;
  // Supersampling: the scene drawn at factor x the image into ss_fbo, then
  // resolved; the edge filter: drawn at 1x into it, then filtered.
  GLuint ss_fbo = 0, ss_color = 0, ss_depth = 0;
  int ss_width = 0, ss_height = 0;
  std::vector<TriVertex> tris;
  std::vector<OverlayVertex> overlay;
  std::vector<PixelRect> label_taken;  // the overlay's labels placed so far, and what they keep clear of
  std::vector<char> glyphs;  // stb_easy_font output

  // The meshes, indexed: their vertices are built and uploaded once per set
  // of versions (DrawMesh::version, all nonzero), and the triangles' order
  // (those that may be under a tool first) again only when the tools'
  // footprints change.
  GLuint mesh_vbo = 0, mesh_ibo = 0;
  std::size_t mesh_vbo_capacity = 0, mesh_ibo_capacity = 0;
  std::vector<std::uint64_t> mesh_versions;  // of what mesh_vbo holds; empty: nothing reusable
  std::vector<TriVertex> mesh_vertices;
  std::vector<std::uint32_t> mesh_triangles;  // three indices a triangle, into mesh_vertices
  std::vector<float> mesh_boxes;              // six floats a triangle: its bounding box, lo then hi
  std::vector<std::uint32_t> mesh_order;      // mesh_triangles, those that may be under a tool first
  std::vector<Footprint> order_footprints;    // what mesh_order was sorted for
  bool order_valid = false;
  GLsizei mesh_shaded = 0, mesh_indices = 0;  // indices of triangles under a tool, of all

  // Work kept from the last frames when its inputs are the same (byte keys
  // of everything each depends on):
  // - the blob shadows of the material (spheres and meshes) in their own
  //   texture, copied into shadow_texture before the boxes' are added;
  // - the tools' shadow map;
  // - the picture before the overlay (scene_texture): drawn again only
  //   when the scene or the camera changed; every frame's is kept that can
  //   be keyed (copied texture to texture: 0.25-0.4 ms).
  GLuint material_shadow_texture = 0, material_shadow_fbo = 0;
  std::vector<unsigned char> key, material_key, boxes_key, tool_key, scene_key;
  bool material_valid = false, blobs_valid = false, tool_valid = false, scene_valid = false;
  GLuint scene_fbo = 0, scene_texture = 0;
  int scene_w = 0, scene_h = 0;
  // The image is drawn into out_fbo (a texture and a depth buffer) and read
  // back with glReadPixels: OSMesa's own buffer (1x1, unused) would be
  // copied out at every glFinish, and copies between it and a texture are
  // drawn quads, between textures memory copies.
  GLuint out_fbo = 0, out_color = 0, out_depth = 0;
  int out_w = 0, out_h = 0;
  std::uint8_t osmesa_pixel[4] = {0, 0, 0, 0};
  bool pack_invert = false;       // GL_MESA_pack_invert: glReadPixels gives the top row first
  std::vector<std::uint8_t> flip;  // without it: the rows read, bottom first
  // The default framebuffer holds the kept picture but for the rectangles
  // the last overlay was drawn in (GL's rows, x0 y0 x1 y1): a kept picture
  // is then restored in those only.
  bool image_holds_kept = false;
  std::vector<DrawBox> part_boxes;  // the boxes of the kept picture
  // The kept picture is the last frame drawn, so the samples' texture holds
  // its scene too (what the edge filter reads beyond a part drawn again).
  bool kept_is_last = false;
  float part_tool_z[2] = {0.0f, 0.0f};  // and its tools' height range (tool_z0, tool_span)
  std::vector<std::array<int, 4>> overlay_rects;
  std::vector<std::uint8_t> overlay_tiles;

  // Pass timing (Renderer::set_pass_timing): glFinish after each pass.
  bool timing = false;
  std::vector<RenderPassTime> times;
  std::chrono::steady_clock::time_point mark_at;
  void mark(const char* pass) {
    if (!timing) return;
    glFinish();
    const auto now = std::chrono::steady_clock::now();
    times.push_back({pass, 1e3 * std::chrono::duration<double>(now - mark_at).count()});
    mark_at = now;
  }
  void invalidate() { material_valid = blobs_valid = tool_valid = scene_valid = kept_is_last = false; mesh_versions.clear(); order_valid = false; }

  void make_current() {
    if (!OSMesaMakeCurrent(context, osmesa_pixel, GL_UNSIGNED_BYTE, 1, 1)) {
      throw RenderError("OSMesaMakeCurrent failed");
    }
    image_holds_kept = false;
  }

  // A framebuffer of a w x h RGBA8 texture and a 24-bit depth buffer, made
  // (the first time) or resized, and left bound; `what` names it in errors.
  static void make_color_depth_target(GLuint& fbo, GLuint& color, GLuint& depth, int w, int h, const char* what) {
    if (fbo == 0) {
      glGenFramebuffers(1, &fbo);
      glGenTextures(1, &color);
      glGenRenderbuffers(1, &depth);
    }
    glBindTexture(GL_TEXTURE_2D, color);
    glTexImage2D(GL_TEXTURE_2D, 0, GL_RGBA8, w, h, 0, GL_RGBA, GL_UNSIGNED_BYTE, nullptr);
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_NEAREST);
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_NEAREST);
    glBindRenderbuffer(GL_RENDERBUFFER, depth);
    glRenderbufferStorage(GL_RENDERBUFFER, GL_DEPTH_COMPONENT24, w, h);
    glBindFramebuffer(GL_FRAMEBUFFER, fbo);
    glFramebufferTexture2D(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_TEXTURE_2D, color, 0);
    glFramebufferRenderbuffer(GL_FRAMEBUFFER, GL_DEPTH_ATTACHMENT, GL_RENDERBUFFER, depth);
    if (glCheckFramebufferStatus(GL_FRAMEBUFFER) != GL_FRAMEBUFFER_COMPLETE) {
      glBindFramebuffer(GL_FRAMEBUFFER, 0);
      throw RenderError(std::string(what) + " (" + std::to_string(w) + "x" + std::to_string(h) + ") is not complete");
    }
  }

  // out_fbo at the image's size (made or resized when needed), bound.
  void bind_out() {
    const int w = image.width, h = image.height;
    if (out_fbo == 0 || out_w != w || out_h != h) {
      make_color_depth_target(out_fbo, out_color, out_depth, w, h, "the image's framebuffer");
      out_w = w;
      out_h = h;
      image_holds_kept = false;
    }
    glBindFramebuffer(GL_FRAMEBUFFER, out_fbo);
  }

  // The image from out_fbo into image.rgba, row 0 at the top (GL's last).
  void read_back() {
    const int w = image.width, h = image.height;
    glBindFramebuffer(GL_READ_FRAMEBUFFER, out_fbo);
    glPixelStorei(GL_PACK_ALIGNMENT, 1);
    if (pack_invert) {
      glPixelStorei(GL_PACK_INVERT_MESA, GL_TRUE);
      glReadPixels(0, 0, w, h, GL_RGBA, GL_UNSIGNED_BYTE, image.rgba.data());
      glPixelStorei(GL_PACK_INVERT_MESA, GL_FALSE);
    } else {
      flip.resize(image.rgba.size());
      glReadPixels(0, 0, w, h, GL_RGBA, GL_UNSIGNED_BYTE, flip.data());
      const std::size_t row = static_cast<std::size_t>(w) * 4;
      for (int y = 0; y < h; ++y) {
        std::memcpy(image.rgba.data() + static_cast<std::size_t>(y) * row,
                    flip.data() + static_cast<std::size_t>(h - 1 - y) * row, row);
      }
    }
    glBindFramebuffer(GL_FRAMEBUFFER, 0);
  }

  void build_programs() {
    using namespace glsl;  // the sources, src/render/shaders.h
    sphere_prog = link_program("sphere", {kSphereVs}, {kLighting, kToolShadow, kSphereFs});
    tri_prog = link_program("triangles", {kTriVs}, {kLighting, kToolShadow, kTriFs});
    sphere_tool_prog = link_program("sphere, tool shadows", {kSphereVs}, {kToolShadowOn, kLighting, kToolShadow, kSphereFs});
    tri_tool_prog = link_program("triangles, tool shadows", {kTriVs}, {kToolShadowOn, kLighting, kToolShadow, kTriFs});
    tool_map_prog = link_program("tool shadow map", {kToolMapVs}, {kToolMapFs});
    ground_prog = link_program("ground", {kGroundVs}, {kLighting, kGroundCommon, kGroundFs});
    sphere_shadow_prog = link_program("sphere shadow", {kShadowCommon, kSphereShadowVs}, {kSphereShadowFs});
    tri_shadow_prog = link_program("box shadow", {kShadowCommon, kTriShadowVs}, {kTriShadowFs});
    line_prog = link_program("lines", {kLineVs}, {kLighting, kLineFs});
    overlay_prog = link_program("overlay", {kOverlayVs}, {kOverlayFs});
    resolve_prog = link_program("resolve", {kResolveVs}, {kResolveFs});
    edge_detect_prog = link_program("edge detect", {kResolveVs}, {kEdgeCommon, kEdgeDetectFs});
    edge_prog = link_program("edge filter", {kResolveVs}, {kEdgeCommon, kEdgeFilterFs});
  }

  // The samples' framebuffer, `factor` times the image on each side (made or
  // resized when needed). False when GL cannot make one that large.
  bool bind_samples(int factor) {
    const int sw = image.width * factor, sh = image.height * factor;
    if (ss_fbo == 0 || ss_width != sw || ss_height != sh) {
      GLint max_size = 0, max_rb = 0;
      glGetIntegerv(GL_MAX_TEXTURE_SIZE, &max_size);
      glGetIntegerv(GL_MAX_RENDERBUFFER_SIZE, &max_rb);
      if (sw > std::min(max_size, max_rb) || sh > std::min(max_size, max_rb)) return false;
      make_color_depth_target(ss_fbo, ss_color, ss_depth, sw, sh, "the supersampling framebuffer");
      ss_width = sw;
      ss_height = sh;
    }
    glBindFramebuffer(GL_FRAMEBUFFER, ss_fbo);
    return true;
  }

  // A full-screen pass of `prog` over the samples' texture into the image
  // (the default framebuffer).
  void full_screen_pass(GLuint prog) {
    bind_out();
    glViewport(0, 0, image.width, image.height);
    glDisable(GL_DEPTH_TEST);
    glDisable(GL_BLEND);
    glUseProgram(prog);
    glActiveTexture(GL_TEXTURE0);
    glBindTexture(GL_TEXTURE_2D, ss_color);
  }

  // The mean of each pixel's samples into the image.
  void resolve(int factor) {
    full_screen_pass(resolve_prog);
    glUniform1i(glGetUniformLocation(resolve_prog, "u_samples"), 0);
    glUniform1i(glGetUniformLocation(resolve_prog, "u_factor"), factor);
    glDrawArrays(GL_TRIANGLES, 0, 3);
  }

  // The edge filter from the 1x scene into the image (shaders.h): a copy that
  // marks edge pixels in the depth buffer (kEdgeDetectFs), then the filter
  // over the marked pixels only (kEdgeFilterFs, rejected by the depth test
  // elsewhere before it runs).
  void edge_filter() {
    full_screen_pass(edge_detect_prog);
    glUniform1i(glGetUniformLocation(edge_detect_prog, "u_image"), 0);
    glEnable(GL_DEPTH_TEST);
    glDepthMask(GL_TRUE);
    glDepthFunc(GL_ALWAYS);
    glDrawArrays(GL_TRIANGLES, 0, 3);
    glUseProgram(edge_prog);
    glUniform1i(glGetUniformLocation(edge_prog, "u_image"), 0);
    glDepthMask(GL_FALSE);
    glDepthFunc(GL_GREATER);  // the triangle is at depth 0.5: marked pixels (0) only
    glDrawArrays(GL_TRIANGLES, 0, 3);
    glDepthMask(GL_TRUE);
    glDepthFunc(GL_LESS);
    glDisable(GL_DEPTH_TEST);
  }

  // Copies the image (the default framebuffer, before the overlay) into
  // scene_texture, made or resized to the image's size.
  void keep_scene_picture() {
    const int w = image.width, h = image.height;
    if (scene_fbo == 0 || scene_w != w || scene_h != h) {
      if (scene_fbo == 0) {
        glGenFramebuffers(1, &scene_fbo);
        glGenTextures(1, &scene_texture);
      }
      glBindTexture(GL_TEXTURE_2D, scene_texture);
      glTexImage2D(GL_TEXTURE_2D, 0, GL_RGBA8, w, h, 0, GL_RGBA, GL_UNSIGNED_BYTE, nullptr);
      glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_NEAREST);
      glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_NEAREST);
      glBindFramebuffer(GL_FRAMEBUFFER, scene_fbo);
      glFramebufferTexture2D(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_TEXTURE_2D, scene_texture, 0);
      if (glCheckFramebufferStatus(GL_FRAMEBUFFER) != GL_FRAMEBUFFER_COMPLETE) {
        glBindFramebuffer(GL_FRAMEBUFFER, 0);
        throw RenderError("the kept picture's framebuffer is not complete");
      }
      scene_w = w;
      scene_h = h;
    }
    copy_texels(out_color, scene_texture, 0, 0, w, h);
  }

  // Text as glyph quads at (ox, oy), `scale` pixels per font pixel.
  void append_text(const std::string& line, float ox, float oy, float scale, const std::uint8_t ink[4]) {
    std::vector<char> text(line.begin(), line.end());
    text.push_back('\0');
    glyphs.resize(64 * 1024);
    const int quads = stb_easy_font_print(0.0f, 0.0f, text.data(), nullptr, glyphs.data(),
                                          static_cast<int>(glyphs.size()));
    for (int q = 0; q < quads; ++q) {
      float xy[4][2];
      for (int k = 0; k < 4; ++k) {
        std::memcpy(xy[k], glyphs.data() + (4 * q + k) * 16, 2 * sizeof(float));
      }
      // Glyph quads are axis-aligned rectangles of whole font pixels.
      append_rect(ox + xy[0][0] * scale, oy + xy[0][1] * scale, ox + xy[2][0] * scale,
                  oy + xy[2][1] * scale, ink, overlay);
    }
  }

  void draw_overlay(const DrawScene& scene) {
    overlay_rects.clear();
    if (scene.text.empty() && scene.overlay.empty() && scene.labels.empty()) return;
    const int scale = std::clamp(static_cast<int>(std::lround(image.height / 400.0)), 1, 6);
    const float line_h = 10.0f * scale, margin = 6.0f * scale;
    overlay.clear();
    const auto text_width = [](const std::string& line) {
      std::vector<char> text(line.begin(), line.end());
      text.push_back('\0');
      return static_cast<float>(stb_easy_font_width(text.data()));
    };
    // The panel of text lines in the top left corner (empty without text).
    float panel_w = 0.0f, panel_h = 0.0f;
    if (!scene.text.empty()) {
      float widest = 0.0f;
      for (const std::string& line : scene.text) widest = std::max(widest, text_width(line));
      panel_w = margin * 2 + widest * scale;
      panel_h = margin * 2 + line_h * static_cast<float>(scene.text.size()) - 3.0f * scale;
    }
    // Shapes first (outlines, arrows, gizmo), then placed labels, then the panel.
    for (const DrawOverlayVertex& v : scene.overlay) {
      overlay.push_back(OverlayVertex{{v.pixel.x(), v.pixel.y()}, {v.color[0], v.color[1], v.color[2], v.color[3]}});
    }
    // Labels. A fixed one (the axes', the legend's) is drawn where it is
    // asked, or just below the panel if it would fall on it. A movable one
    // (a force's value, which follows its arrow anywhere) keeps clear of
    // the panel, of the scene's label_clear rectangles (the colour legend)
    // and of every label drawn before it, and stays within the image: where
    // it is asked (moved inside the image) if that is free, else at the
    // nearest free place just below or just above one of those (where it was
    // asked when there is none).
    label_taken.clear();
    if (panel_w > 0.0f) label_taken.push_back(PixelRect{Eigen::Vector2f::Zero(), Eigen::Vector2f(panel_w, panel_h)});
    label_taken.insert(label_taken.end(), scene.label_clear.begin(), scene.label_clear.end());
    const auto hits = [](const PixelRect& a, const PixelRect& b) {
      return a.min.x() < b.max.x() && b.min.x() < a.max.x() && a.min.y() < b.max.y() && b.min.y() < a.max.y();
    };
    const auto is_free = [&](const PixelRect& r) {
      return std::none_of(label_taken.begin(), label_taken.end(), [&](const PixelRect& t) { return hits(r, t); });
    };
    const float gap = 2.0f * static_cast<float>(scale);
    for (const bool movable : {false, true}) {
      for (const DrawLabel& label : scene.labels) {
        if (label.movable != movable) continue;
        const std::uint8_t ink[4] = {label.color[0], label.color[1], label.color[2], label.color[3]};
        const float w = text_width(label.text) * static_cast<float>(scale);
        float x = label.pixel.x(), y = label.pixel.y();
        if (movable) {  // within the image, where it can be read (a long arrow may leave it)
          x = std::clamp(x, 0.0f, std::max(0.0f, static_cast<float>(image.width) - w));
          y = std::clamp(y, 0.0f, std::max(0.0f, static_cast<float>(image.height) - line_h));
        }
        const auto box = [&](float top) { return PixelRect{Eigen::Vector2f(x, top), Eigen::Vector2f(x + w, top + line_h)}; };
        if (!movable) {
          if (x < panel_w && x + w > 0.0f && y < panel_h && y + line_h > 0.0f) y = panel_h + gap;
        } else if (!is_free(box(y))) {
          float best = y, best_distance = std::numeric_limits<float>::infinity();
          const std::size_t taken = label_taken.size();
          for (std::size_t k = 0; k < taken; ++k) {
            for (const float top : {label_taken[k].max.y() + gap, label_taken[k].min.y() - line_h - gap}) {
              const float distance = std::abs(top - y);
              if (distance < best_distance && top >= 0.0f && top + line_h <= static_cast<float>(image.height) &&
                  is_free(box(top))) {
                best = top;
                best_distance = distance;
              }
            }
          }
          y = best;
        }
        label_taken.push_back(box(y));
        append_text(label.text, x, y, static_cast<float>(scale), ink);
      }
    }
    if (!scene.text.empty()) {
      const std::uint8_t panel[4] = {0, 0, 0, 140};
      append_rect(0.0f, 0.0f, panel_w, panel_h, panel, overlay);
      const std::uint8_t ink[4] = {235, 235, 230, 255};
      for (std::size_t l = 0; l < scene.text.size(); ++l) {
        append_text(scene.text[l], margin, margin + line_h * static_cast<float>(l), static_cast<float>(scale), ink);
      }
    }
    // The tiles it covers (kOverlayTile pixels a side, whole rows of them
    // merged), so that a kept picture is restored under them only.
    const int tiles_x = (image.width + kOverlayTile - 1) / kOverlayTile;
    const int tiles_y = (image.height + kOverlayTile - 1) / kOverlayTile;
    overlay_tiles.assign(static_cast<std::size_t>(tiles_x) * static_cast<std::size_t>(tiles_y), 0);
    for (std::size_t v = 0; v + 2 < overlay.size(); v += 3) {
      float x0 = 1e30f, y0 = 1e30f, x1 = -1e30f, y1 = -1e30f;
      for (std::size_t k = v; k < v + 3; ++k) {
        x0 = std::min(x0, overlay[k].pos[0]);
        x1 = std::max(x1, overlay[k].pos[0]);
        y0 = std::min(y0, overlay[k].pos[1]);
        y1 = std::max(y1, overlay[k].pos[1]);
      }
      // A pixel is drawn when its centre is inside; one pixel of margin.
      const int tx0 = std::clamp(static_cast<int>(std::floor(x0)) - 1, 0, image.width - 1) / kOverlayTile;
      const int tx1 = std::clamp(static_cast<int>(std::ceil(x1)) + 1, 0, image.width - 1) / kOverlayTile;
      const int ty0 = std::clamp(static_cast<int>(std::floor(y0)) - 1, 0, image.height - 1) / kOverlayTile;
      const int ty1 = std::clamp(static_cast<int>(std::ceil(y1)) + 1, 0, image.height - 1) / kOverlayTile;
      if (!(x1 >= 0.0f && y1 >= 0.0f && x0 < image.width && y0 < image.height)) continue;
      for (int ty = ty0; ty <= ty1; ++ty) {
        for (int tx = tx0; tx <= tx1; ++tx) overlay_tiles[static_cast<std::size_t>(ty * tiles_x + tx)] = 1;
      }
    }
    for (int ty = 0; ty < tiles_y; ++ty) {
      for (int tx = 0; tx < tiles_x;) {
        if (!overlay_tiles[static_cast<std::size_t>(ty * tiles_x + tx)]) {
          ++tx;
          continue;
        }
        int end = tx;
        while (end < tiles_x && overlay_tiles[static_cast<std::size_t>(ty * tiles_x + end)]) ++end;
        // GL's rows count from the bottom; the overlay's pixels from the top.
        const int x0 = tx * kOverlayTile, x1 = std::min(end * kOverlayTile, image.width);
        const int top = ty * kOverlayTile, bottom = std::min((ty + 1) * kOverlayTile, image.height);
        overlay_rects.push_back({x0, image.height - bottom, x1, image.height - top});
        tx = end;
      }
    }
    glDisable(GL_DEPTH_TEST);
    glEnable(GL_BLEND);
    glBlendEquation(GL_FUNC_ADD);
    glBlendFunc(GL_SRC_ALPHA, GL_ONE_MINUS_SRC_ALPHA);
    glUseProgram(overlay_prog);
    glUniform2f(glGetUniformLocation(overlay_prog, "u_size"), static_cast<float>(image.width),
                static_cast<float>(image.height));
    glBindBuffer(GL_ARRAY_BUFFER, overlay_vbo);
    upload(GL_ARRAY_BUFFER, overlay_capacity, overlay.data(), overlay.size() * sizeof(OverlayVertex));
    glVertexAttribPointer(0, 2, GL_FLOAT, GL_FALSE, sizeof(OverlayVertex), nullptr);
    glVertexAttribPointer(1, 4, GL_UNSIGNED_BYTE, GL_TRUE, sizeof(OverlayVertex),
                          reinterpret_cast<void*>(offsetof(OverlayVertex, color)));
    glEnableVertexAttribArray(0);
    glEnableVertexAttribArray(1);
    glDrawArrays(GL_TRIANGLES, 0, static_cast<GLsizei>(overlay.size()));
    glDisable(GL_BLEND);
  }
};

Renderer::Renderer(int width, int height) : m_impl(std::make_unique<Impl>()) {
  if (width < 1 || height < 1 || width > kMaxImageSize || height > kMaxImageSize) {
    throw RenderError("image size " + std::to_string(width) + "x" + std::to_string(height) +
                      " is out of range 1.." + std::to_string(kMaxImageSize));
  }
  const int attribs[] = {OSMESA_FORMAT, OSMESA_RGBA, OSMESA_DEPTH_BITS, 24, OSMESA_STENCIL_BITS, 0,
                         OSMESA_ACCUM_BITS, 0, OSMESA_PROFILE, OSMESA_CORE_PROFILE,
                         OSMESA_CONTEXT_MAJOR_VERSION, 3, OSMESA_CONTEXT_MINOR_VERSION, 3, 0};
  m_impl->context = OSMesaCreateContextAttribs(attribs, nullptr);
  if (m_impl->context == nullptr) {
    throw NoContextError(
        "cannot create an OpenGL 3.3 core-profile context with OSMesa (libOSMesa, Mesa's "
        "off-screen renderer): is libosmesa6 installed, and is Mesa's llvmpipe driver available?");
  }
  m_impl->image.resize(width, height);
  m_impl->make_current();
  GLint major = 0, minor = 0;
  glGetIntegerv(GL_MAJOR_VERSION, &major);
  glGetIntegerv(GL_MINOR_VERSION, &minor);
  if (major * 10 + minor < 33) {
    throw NoContextError("OSMesa gave OpenGL " + std::to_string(major) + "." +
                         std::to_string(minor) + "; the renderer needs 3.3 or later");
  }
  GLint max_w = 0, max_h = 0;
  OSMesaGetIntegerv(OSMESA_MAX_WIDTH, &max_w);
  OSMesaGetIntegerv(OSMESA_MAX_HEIGHT, &max_h);
  if ((max_w > 0 && width > max_w) || (max_h > 0 && height > max_h)) {
    throw RenderError("image size " + std::to_string(width) + "x" + std::to_string(height) +
                      " is larger than OSMesa's limit " + std::to_string(max_w) + "x" +
                      std::to_string(max_h));
  }
  glGenVertexArrays(1, &m_impl->vao);
  glBindVertexArray(m_impl->vao);
  GLuint buffers[5];
  glGenBuffers(5, buffers);
  m_impl->quad_ibo = buffers[4];
  m_impl->sphere_vbo = buffers[0];
  m_impl->tri_vbo = buffers[1];
  m_impl->line_vbo = buffers[2];
  m_impl->overlay_vbo = buffers[3];
  // RGBA8, not R8: llvmpipe draws and samples R8 on a much slower path.
  m_impl->shadow_texture = make_shadow_texture(kShadowSize);
  glGenFramebuffers(1, &m_impl->shadow_fbo);
  glBindFramebuffer(GL_FRAMEBUFFER, m_impl->shadow_fbo);
  glFramebufferTexture2D(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_TEXTURE_2D, m_impl->shadow_texture, 0);
  if (glCheckFramebufferStatus(GL_FRAMEBUFFER) != GL_FRAMEBUFFER_COMPLETE) {
    throw RenderError("the shadow framebuffer is not complete");
  }
  // The tools' shadow map: a colour texture (RGBA8, as above) and a depth
  // buffer that keeps the highest underside.
  m_impl->tool_texture = make_shadow_texture(kToolShadowSize);
  glGenRenderbuffers(1, &m_impl->tool_depth);
  glBindRenderbuffer(GL_RENDERBUFFER, m_impl->tool_depth);
  glRenderbufferStorage(GL_RENDERBUFFER, GL_DEPTH_COMPONENT24, kToolShadowSize, kToolShadowSize);
  glGenFramebuffers(1, &m_impl->tool_fbo);
  glBindFramebuffer(GL_FRAMEBUFFER, m_impl->tool_fbo);
  glFramebufferTexture2D(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_TEXTURE_2D, m_impl->tool_texture, 0);
  glFramebufferRenderbuffer(GL_FRAMEBUFFER, GL_DEPTH_ATTACHMENT, GL_RENDERBUFFER, m_impl->tool_depth);
  if (glCheckFramebufferStatus(GL_FRAMEBUFFER) != GL_FRAMEBUFFER_COMPLETE) {
    throw RenderError("the tools' shadow framebuffer is not complete");
  }
  glGenBuffers(1, &m_impl->tool_vbo);
  glGenBuffers(1, &m_impl->mesh_vbo);
  glGenBuffers(1, &m_impl->mesh_ibo);
  // The material's blob shadows, kept between frames (shadow_texture gets them and the boxes').
  m_impl->material_shadow_texture = make_shadow_texture(kShadowSize);
  glGenFramebuffers(1, &m_impl->material_shadow_fbo);
  glBindFramebuffer(GL_FRAMEBUFFER, m_impl->material_shadow_fbo);
  glFramebufferTexture2D(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_TEXTURE_2D, m_impl->material_shadow_texture, 0);
  if (glCheckFramebufferStatus(GL_FRAMEBUFFER) != GL_FRAMEBUFFER_COMPLETE) {
    throw RenderError("the material's shadow framebuffer is not complete");
  }
  glBindFramebuffer(GL_FRAMEBUFFER, 0);
  GLint extensions = 0;
  glGetIntegerv(GL_NUM_EXTENSIONS, &extensions);
  for (GLint e = 0; e < extensions; ++e) {
    const GLubyte* name = glGetStringi(GL_EXTENSIONS, static_cast<GLuint>(e));
    if (name && std::strcmp(reinterpret_cast<const char*>(name), "GL_MESA_pack_invert") == 0) m_impl->pack_invert = true;
  }
  m_impl->build_programs();
}

void Renderer::set_pass_timing(bool on) { m_impl->timing = on; }

const std::vector<RenderPassTime>& Renderer::pass_times() const { return m_impl->times; }

Renderer::~Renderer() {
  if (m_impl && m_impl->context) OSMesaDestroyContext(m_impl->context);
}

void Renderer::resize(int width, int height) {
  if (width < 1 || height < 1 || width > kMaxImageSize || height > kMaxImageSize) {
    throw RenderError("image size " + std::to_string(width) + "x" + std::to_string(height) +
                      " is out of range 1.." + std::to_string(kMaxImageSize));
  }
  m_impl->image.resize(width, height);
  m_impl->make_current();
  m_impl->invalidate();
}

int Renderer::width() const { return m_impl->image.width; }
int Renderer::height() const { return m_impl->image.height; }

std::string Renderer::description() const {
  const auto str = [](GLenum e) {
    const GLubyte* s = glGetString(e);
    return s ? std::string(reinterpret_cast<const char*>(s)) : std::string("?");
  };
  return str(GL_RENDERER) + ", OpenGL " + str(GL_VERSION);
}

const Image& Renderer::render(const DrawScene& scene, const Camera& camera) {
  Impl& r = *m_impl;
  if (OSMesaGetCurrentContext() != r.context) r.make_current();
  r.times.clear();
  r.mark_at = std::chrono::steady_clock::now();
  r.bind_out();
  const int w = r.image.width, h = r.image.height;
  glBindVertexArray(r.vao);
  // Anti-aliasing by supersampling: the scene at factor x the size, each
  // pixel the mean of its samples; or by the edge filter, the scene at 1x
  // into the samples' framebuffer, then filtered into the image. Either way
  // the overlay is drawn after, at 1x, untouched.
  int factor = std::clamp(scene.supersample, 1, kMaxSupersample);
  bool filter = scene.edge_filter && factor == 1;

  const Eigen::Matrix4f view = camera.view_matrix().cast<float>();
  const Eigen::Matrix4f proj = camera.projection_matrix(static_cast<double>(w) / h).cast<float>();
  const Eigen::Matrix3f view3 = view.block<3, 3>(0, 0);
  // Key light from the upper left, in front; fill from the right (view space).
  const Eigen::Vector3f key = Eigen::Vector3f(-0.45f, 0.75f, 0.5f).normalized();
  const Eigen::Vector3f fill = Eigen::Vector3f(0.7f, -0.1f, 0.45f).normalized();
  const Eigen::Vector3f up_view = view3 * Eigen::Vector3f::UnitZ();
  const Eigen::Vector3f background_linear = scene.background.cwiseProduct(scene.background);
  const DrawGround& g = scene.ground;
  // The view is a rotation and a translation: its inverse is (R^T, -R^T t).
  Eigen::Matrix4f view_inv = Eigen::Matrix4f::Identity();
  view_inv.block<3, 3>(0, 0) = view3.transpose();
  view_inv.block<3, 1>(0, 3) = -(view3.transpose() * view.block<3, 1>(0, 3));
  // The tools' shadows: the undersides' heights in the map are 0..1 over the
  // z range they span (from the lowest corner of a box to the highest centre;
  // a receiver's height is not quantised), so the 8 bits are spent where the
  // undersides are.
  const bool tool_shadows = scene.tool_shadows && !scene.boxes.empty();
  float tool_z0 = 0.0f, tool_span = 1.0f;
  if (tool_shadows) {
    float lo = 1e30f, hi = -1e30f;
    for (const DrawBox& box : scene.boxes) {
      const float reach = box.axes.row(2).cwiseAbs().dot(box.half_extent);
      lo = std::min(lo, box.center.z() - reach);
      hi = std::max(hi, box.center.z());
    }
    tool_z0 = lo;
    tool_span = std::max(hi - lo, 1e-4f);
  }
  const auto common = [&](GLuint prog) {
    glUseProgram(prog);
    set_mat4(prog, "u_view", view);
    set_mat4(prog, "u_view_inv", view_inv);
    glUniform2f(glGetUniformLocation(prog, "u_tool_z"), tool_z0, tool_span);
    set_float(prog, "u_tool_bias", 2.5f * tool_span / 255.0f + 1e-4f * g.half_size);
    set_float(prog, "u_tool_fade", 0.15f * g.half_size);
    glUniform1i(glGetUniformLocation(prog, "u_tool_shadow"), 1);
    set_mat4(prog, "u_proj", proj);
    set_vec3(prog, "u_key_dir", key);
    set_vec3(prog, "u_fill_dir", fill);
    set_vec3(prog, "u_up_view", up_view);
    glUniform2f(glGetUniformLocation(prog, "u_ground_center"), g.center.x(), g.center.y());
    set_float(prog, "u_ground_half", g.half_size);
    set_float(prog, "u_ground_z", g.z);
    set_float(prog, "u_grid_step", g.grid_step);
    set_vec3(prog, "u_background", background_linear);
    glUniform1i(glGetUniformLocation(prog, "u_shadow"), 0);
    set_float(prog, "u_supersample", static_cast<float>(factor));
  };

  // What may be under a tool is drawn with the shadow lookup, the rest
  // without: llvmpipe pays for the lookup in every fragment a program with it
  // draws, and most of a frame is under no tool. May be: its bounding box
  // overlaps a tool's (x, y) box grown by two texels of the map (the soft
  // outline) and its bottom is below the tool's top. Everything else would
  // get a lookup that finds no tool, so the picture is the same.
  r.footprints.clear();
  if (tool_shadows) {
    const float grow = 4.0f * g.half_size / kToolShadowSize;
    for (const DrawBox& box : scene.boxes) {
      const Eigen::Vector3f reach = box.axes.cwiseAbs() * box.half_extent;
      r.footprints.push_back({box.center.x() - reach.x() - grow, box.center.y() - reach.y() - grow,
                              box.center.x() + reach.x() + grow, box.center.y() + reach.y() + grow,
                              box.center.z() + reach.z()});
    }
  }
  const auto under_tool = [&](const Eigen::Vector3f& lo, const Eigen::Vector3f& hi, std::size_t skip) {
    for (std::size_t k = 0; k < r.footprints.size(); ++k) {
      const Impl::Footprint& f = r.footprints[k];
      if (k != skip && lo.x() <= f.x1 && hi.x() >= f.x0 && lo.y() <= f.y1 && hi.y() >= f.y0 && lo.z() < f.top) {
        return true;
      }
    }
    return false;
  };
  constexpr std::size_t kNoSkip = static_cast<std::size_t>(-1);

  // Upload: boxes as triangles (those that may be under a tool first),
  // meshes as indexed triangles (likewise), spheres as quads (likewise).
  r.tris.clear();
  r.plain_tris.clear();
  for (std::size_t k = 0; k < scene.boxes.size(); ++k) {
    const DrawBox& box = scene.boxes[k];
    const Eigen::Vector3f reach = box.axes.cwiseAbs() * box.half_extent;
    append_box(box, under_tool(box.center - reach, box.center + reach, k) ? r.tris : r.plain_tris);
  }
  const GLsizei tri_shaded = static_cast<GLsizei>(r.tris.size());
  r.tris.insert(r.tris.end(), r.plain_tris.begin(), r.plain_tris.end());
  const GLsizei tri_count = static_cast<GLsizei>(r.tris.size());
  if (tri_count > 0) {
    glBindBuffer(GL_ARRAY_BUFFER, r.tri_vbo);
    upload(GL_ARRAY_BUFFER, r.tri_capacity, r.tris.data(), r.tris.size() * sizeof(TriVertex));
  }
  // The meshes: their vertices anew only when their versions changed.
  r.key.clear();
  const bool meshes_kept = put_mesh_versions(r.key, scene.meshes);
  std::vector<std::uint64_t> versions;
  if (meshes_kept) {
    for (const DrawMesh& mesh : scene.meshes) versions.push_back(mesh.version);
  }
  const bool meshes_anew = !meshes_kept || versions != r.mesh_versions || r.mesh_versions.empty();
  if (meshes_anew) {
    r.mesh_vertices.clear();
    r.mesh_triangles.clear();
    r.mesh_boxes.clear();
    for (const DrawMesh& mesh : scene.meshes) {
      const std::uint8_t c[4] = {to8(mesh.color.x()), to8(mesh.color.y()), to8(mesh.color.z()), 255};
      const std::uint32_t base = static_cast<std::uint32_t>(r.mesh_vertices.size());
      for (std::size_t i = 0; i < mesh.positions.size(); ++i) {
        TriVertex v;
        std::memcpy(v.pos, mesh.positions[i].data(), sizeof v.pos);
        const Eigen::Vector3f n = i < mesh.normals.size() ? mesh.normals[i] : Eigen::Vector3f::UnitZ();
        std::memcpy(v.normal, n.data(), sizeof v.normal);
        std::memcpy(v.color, c, sizeof v.color);
        r.mesh_vertices.push_back(v);
      }
      for (std::size_t t = 0; t + 2 < mesh.indices.size(); t += 3) {
        const std::uint32_t i[3] = {mesh.indices[t], mesh.indices[t + 1], mesh.indices[t + 2]};
        if (i[0] >= mesh.positions.size() || i[1] >= mesh.positions.size() || i[2] >= mesh.positions.size()) continue;
        Eigen::Vector3f lo = mesh.positions[i[0]], hi = lo;
        for (int k = 1; k < 3; ++k) {
          lo = lo.cwiseMin(mesh.positions[i[k]]);
          hi = hi.cwiseMax(mesh.positions[i[k]]);
        }
        for (int k = 0; k < 3; ++k) r.mesh_triangles.push_back(base + i[k]);
        r.mesh_boxes.insert(r.mesh_boxes.end(), {lo.x(), lo.y(), lo.z(), hi.x(), hi.y(), hi.z()});
      }
    }
    if (!r.mesh_vertices.empty()) {
      glBindBuffer(GL_ARRAY_BUFFER, r.mesh_vbo);
      upload(GL_ARRAY_BUFFER, r.mesh_vbo_capacity, r.mesh_vertices.data(), r.mesh_vertices.size() * sizeof(TriVertex));
    }
    r.mesh_versions = meshes_kept ? versions : std::vector<std::uint64_t>{};
    r.order_valid = false;
  }
  const auto same_footprints = [](const std::vector<Impl::Footprint>& a, const std::vector<Impl::Footprint>& b) {
    return a.size() == b.size() && (a.empty() || std::memcmp(a.data(), b.data(), a.size() * sizeof(Impl::Footprint)) == 0);
  };
  if (!r.order_valid || !same_footprints(r.footprints, r.order_footprints)) {
    r.mesh_order.resize(r.mesh_triangles.size());
    std::size_t front = 0;
    for (int pass = 0; pass < 2; ++pass) {  // those that may be under a tool, then the others
      for (std::size_t t = 0; 3 * t < r.mesh_triangles.size(); ++t) {
        const float* b = r.mesh_boxes.data() + 6 * t;
        if (under_tool(Eigen::Vector3f(b[0], b[1], b[2]), Eigen::Vector3f(b[3], b[4], b[5]), kNoSkip) != (pass == 0)) {
          continue;
        }
        std::copy(r.mesh_triangles.begin() + static_cast<std::ptrdiff_t>(3 * t),
                  r.mesh_triangles.begin() + static_cast<std::ptrdiff_t>(3 * t + 3), r.mesh_order.begin() +
                  static_cast<std::ptrdiff_t>(front));
        front += 3;
      }
      if (pass == 0) r.mesh_shaded = static_cast<GLsizei>(front);
    }
    r.mesh_indices = static_cast<GLsizei>(front);
    if (!r.mesh_order.empty()) {
      glBindBuffer(GL_ELEMENT_ARRAY_BUFFER, r.mesh_ibo);
      upload(GL_ELEMENT_ARRAY_BUFFER, r.mesh_ibo_capacity, r.mesh_order.data(), r.mesh_order.size() * sizeof(std::uint32_t));
    }
    r.order_footprints = r.footprints;
    r.order_valid = true;
  }
  const GLsizei sphere_count = static_cast<GLsizei>(scene.spheres.size());
  GLsizei sphere_shaded = 0;
  if (sphere_count > 0) {
    // Not instanced: llvmpipe runs its vertex pipeline once per instance,
    // which for thousands of four-vertex instances costs more than the
    // pixels. Each sphere is four vertices (gl_VertexID & 3 is the corner)
    // drawn by one indexed call.
    r.quads.resize(4 * scene.spheres.size());
    std::size_t at = 0;
    for (int pass = 0; pass < 2; ++pass) {  // those that may be under a tool, then the others
      for (const DrawSphere& sp : scene.spheres) {
        const Eigen::Vector3f rad = Eigen::Vector3f::Constant(sp.radius);
        if (under_tool(sp.center - rad, sp.center + rad, kNoSkip) != (pass == 0)) continue;
        r.quads[4 * at] = sp;
        r.quads[4 * at + 1] = sp;
        r.quads[4 * at + 2] = sp;
        r.quads[4 * at + 3] = sp;
        ++at;
      }
      if (pass == 0) sphere_shaded = static_cast<GLsizei>(at);
    }
    glBindBuffer(GL_ARRAY_BUFFER, r.sphere_vbo);
    upload(GL_ARRAY_BUFFER, r.sphere_capacity, r.quads.data(), r.quads.size() * sizeof(DrawSphere));
    if (r.quad_ibo_spheres < scene.spheres.size()) {
      const std::size_t n = std::max(scene.spheres.size(), 2 * r.quad_ibo_spheres);
      r.quad_indices.resize(6 * n);
      for (std::size_t i = 0; i < n; ++i) {
        const std::uint32_t b = static_cast<std::uint32_t>(4 * i);
        const std::uint32_t q[6] = {b, b + 1, b + 2, b + 2, b + 1, b + 3};
        std::copy(q, q + 6, r.quad_indices.begin() + static_cast<std::ptrdiff_t>(6 * i));
      }
      glBindBuffer(GL_ELEMENT_ARRAY_BUFFER, r.quad_ibo);
      glBufferData(GL_ELEMENT_ARRAY_BUFFER,
                   static_cast<GLsizeiptr>(r.quad_indices.size() * sizeof(std::uint32_t)),
                   r.quad_indices.data(), GL_STATIC_DRAW);
      r.quad_ibo_spheres = n;
    }
  }
  // Spheres first .. first + count - 1 of the uploaded quads.
  const auto draw_quads = [&](GLsizei first, GLsizei count) {
    if (count <= 0) return;
    glBindBuffer(GL_ELEMENT_ARRAY_BUFFER, r.quad_ibo);
    glDrawElements(GL_TRIANGLES, 6 * count, GL_UNSIGNED_INT,
                   reinterpret_cast<void*>(static_cast<std::size_t>(first) * 6 * sizeof(std::uint32_t)));
  };
  const auto bind_tri_buffer = [&](GLuint vbo) {
    glBindBuffer(GL_ARRAY_BUFFER, vbo);
    glVertexAttribPointer(0, 3, GL_FLOAT, GL_FALSE, sizeof(TriVertex), nullptr);
    glVertexAttribPointer(1, 3, GL_FLOAT, GL_FALSE, sizeof(TriVertex),
                          reinterpret_cast<void*>(offsetof(TriVertex, normal)));
    glVertexAttribPointer(2, 4, GL_UNSIGNED_BYTE, GL_TRUE, sizeof(TriVertex),
                          reinterpret_cast<void*>(offsetof(TriVertex, color)));
    for (GLuint a = 0; a < 3; ++a) {
      glEnableVertexAttribArray(a);
      glVertexAttribDivisor(a, 0);
    }
  };
  const auto bind_tris = [&]() { bind_tri_buffer(r.tri_vbo); };
  const auto bind_mesh = [&]() { bind_tri_buffer(r.mesh_vbo); };
  // Mesh indices first .. first + count - 1 of the sorted triangles.
  const auto draw_mesh = [&](GLsizei first, GLsizei count) {
    if (count <= 0) return;
    glBindBuffer(GL_ELEMENT_ARRAY_BUFFER, r.mesh_ibo);
    glDrawElements(GL_TRIANGLES, count, GL_UNSIGNED_INT,
                   reinterpret_cast<void*>(static_cast<std::size_t>(first) * sizeof(std::uint32_t)));
  };
  const auto bind_spheres = [&]() {
    glBindBuffer(GL_ARRAY_BUFFER, r.sphere_vbo);
    glVertexAttribPointer(0, 4, GL_FLOAT, GL_FALSE, sizeof(DrawSphere), nullptr);
    glVertexAttribPointer(1, 4, GL_UNSIGNED_BYTE, GL_TRUE, sizeof(DrawSphere),
                          reinterpret_cast<void*>(offsetof(DrawSphere, color)));
    glEnableVertexAttribArray(0);
    glEnableVertexAttribArray(1);
    glDisableVertexAttribArray(2);
  };
  const auto unbind = [&]() {
    for (GLuint a = 0; a < 3; ++a) {
      glVertexAttribDivisor(a, 0);
      glDisableVertexAttribArray(a);
    }
  };
  r.mark(meshes_anew && !scene.meshes.empty() ? "prepare, meshes anew" : "prepare");

  // Shadows: seen from straight above into the shadow texture; the
  // material's (spheres and meshes) into a texture of their own, kept while
  // they and the ground stay put, then copied and the boxes' added.
  const bool draw_ground = g.enabled && camera.eye().z() > g.z;
  if (draw_ground) {
    r.key.clear();
    put_ground(r.key, g);
    put_bytes(r.key, scene.spheres.data(), scene.spheres.size() * sizeof(DrawSphere));
    const bool material_keyable = put_mesh_versions(r.key, scene.meshes);
    const bool material_same = material_keyable && r.material_valid && r.key == r.material_key;
    if (!material_same) {
      r.material_key.swap(r.key);
      r.material_valid = material_keyable;
      glBindFramebuffer(GL_FRAMEBUFFER, r.material_shadow_fbo);
      glViewport(0, 0, kShadowSize, kShadowSize);
      glClearColor(0.0f, 0.0f, 0.0f, 0.0f);
      glClear(GL_COLOR_BUFFER_BIT);
      if (g.shadows) {
        glDisable(GL_DEPTH_TEST);
        glEnable(GL_BLEND);
        glBlendEquation(GL_FUNC_ADD);
        glBlendFunc(GL_ONE, GL_ONE);
        if (sphere_count > 0) {
          common(r.sphere_shadow_prog);
          bind_spheres();
          glDisableVertexAttribArray(1);
          draw_quads(0, sphere_count);
          unbind();
        }
        if (r.mesh_indices > 0) {
          // Closed surfaces: their downward faces only, counted twice
          // (DrawMesh::closed). Seen from above with x and y kept, a face
          // that looks up is counter-clockwise, GL's front.
          const bool closed = std::all_of(scene.meshes.begin(), scene.meshes.end(),
                                          [](const DrawMesh& m) { return m.closed; });
          common(r.tri_shadow_prog);
          set_float(r.tri_shadow_prog, "u_layers", closed ? 2.0f : 1.0f);
          bind_mesh();
          glDisableVertexAttribArray(1);
          glDisableVertexAttribArray(2);
          if (closed) {
            glEnable(GL_CULL_FACE);
            glCullFace(GL_FRONT);
          }
          draw_mesh(0, r.mesh_indices);
          glDisable(GL_CULL_FACE);
          unbind();
        }
        glDisable(GL_BLEND);
      }
    }
    r.key.clear();
    for (const DrawBox& box : scene.boxes) put_box_shape(r.key, box);
    const bool boxes_drawn = !material_same || !r.blobs_valid || r.key != r.boxes_key;
    if (boxes_drawn) {
      r.boxes_key.swap(r.key);
      r.blobs_valid = true;
      copy_texels(r.material_shadow_texture, r.shadow_texture, 0, 0, kShadowSize, kShadowSize);
      if (g.shadows && tri_count > 0) {
        glBindFramebuffer(GL_FRAMEBUFFER, r.shadow_fbo);
        glViewport(0, 0, kShadowSize, kShadowSize);
        glDisable(GL_DEPTH_TEST);
        glEnable(GL_BLEND);
        glBlendEquation(GL_FUNC_ADD);
        glBlendFunc(GL_ONE, GL_ONE);
        common(r.tri_shadow_prog);
        set_float(r.tri_shadow_prog, "u_layers", 1.0f);
        bind_tris();
        glDisableVertexAttribArray(1);
        glDisableVertexAttribArray(2);
        glDrawArrays(GL_TRIANGLES, 0, tri_count);
        unbind();
        glDisable(GL_BLEND);
      }
    }
    glBindFramebuffer(GL_FRAMEBUFFER, 0);
    r.mark(!material_same ? "blob shadows" : boxes_drawn ? "blob shadows, boxes' only" : "blob shadows kept");
  }

  // The tools' shadow map: the boxes' undersides seen from straight above,
  // drawn again only when a box or the ground moved.
  if (tool_shadows) {
    r.key.clear();
    put_ground(r.key, g);
    for (const DrawBox& box : scene.boxes) put_box_shape(r.key, box);
    const bool map_drawn = !r.tool_valid || r.key != r.tool_key;
    if (map_drawn) {
      r.tool_key.swap(r.key);
      r.tool_valid = true;
      r.tool_tris.clear();
      for (const DrawBox& box : scene.boxes) append_box(box, r.tool_tris, true);
      glBindFramebuffer(GL_FRAMEBUFFER, r.tool_fbo);
      glViewport(0, 0, kToolShadowSize, kToolShadowSize);
      clear_for_opaque(Eigen::Vector4f::Zero());
      glDisable(GL_CULL_FACE);
      common(r.tool_map_prog);
      glBindBuffer(GL_ARRAY_BUFFER, r.tool_vbo);
      upload(GL_ARRAY_BUFFER, r.tool_capacity, r.tool_tris.data(), r.tool_tris.size() * sizeof(TriVertex));
      glVertexAttribPointer(0, 3, GL_FLOAT, GL_FALSE, sizeof(TriVertex), nullptr);
      glEnableVertexAttribArray(0);
      glDrawArrays(GL_TRIANGLES, 0, static_cast<GLsizei>(r.tool_tris.size()));
      unbind();
      glBindFramebuffer(GL_FRAMEBUFFER, 0);
    }
    glActiveTexture(GL_TEXTURE1);
    glBindTexture(GL_TEXTURE_2D, r.tool_texture);
    glActiveTexture(GL_TEXTURE0);
    r.mark(map_drawn ? "tool map" : "tool map kept");
  }

  // The picture before the overlay: kept when everything it shows and the
  // camera are as in the last frame drawn (the overlay changes every frame).
  r.key.clear();
  put(r.key, w);
  put(r.key, h);
  put(r.key, factor);
  put(r.key, filter);
  put(r.key, tool_shadows);
  put(r.key, draw_ground);
  put_ground(r.key, g);
  put_bytes(r.key, scene.background.data(), sizeof(float) * 3);
  put_bytes(r.key, view.data(), sizeof(float) * 16);
  put_bytes(r.key, proj.data(), sizeof(float) * 16);
  put_bytes(r.key, scene.spheres.data(), scene.spheres.size() * sizeof(DrawSphere));
  put_bytes(r.key, scene.lines.data(), scene.lines.size() * sizeof(DrawLineVertex));
  const bool scene_keyable = put_mesh_versions(r.key, scene.meshes);
  const std::size_t static_bytes = r.key.size();  // all but the boxes
  for (const DrawBox& box : scene.boxes) {
    put_box_shape(r.key, box);
    put_bytes(r.key, box.color.data(), sizeof(float) * 3);
  }
  const bool scene_same = scene_keyable && r.scene_valid && r.key == r.scene_key && r.scene_w == w && r.scene_h == h;
  // Every picture that can be keyed is kept for the next frames: the copy
  // (texture to texture) costs 0.25-0.4 ms at 1280x720, a frame drawn again
  // 40-90.
  bool keep_scene = !scene_same && scene_keyable;
  // Only boxes changed since the last frame drawn, which is kept: only the
  // screen rectangle of the changed boxes' columns (from their tops down to
  // the ground, their shadows' soft edge included), old and new places, is
  // drawn again (no spheres: their order under the tools could change).
  bool part = false;
  int px0 = 0, py0 = 0, px1 = 0, py1 = 0;  // GL's pixels, x0 y0 inclusive, x1 y1 exclusive
  if (!scene_same && scene_keyable && r.scene_valid && r.kept_is_last && r.scene_w == w && r.scene_h == h && factor == 1 &&
      sphere_count == 0 && !scene.boxes.empty() && r.scene_key.size() == r.key.size() &&
      std::memcmp(r.scene_key.data(), r.key.data(), static_bytes) == 0 && r.part_boxes.size() == scene.boxes.size()) {
    const bool all = r.part_tool_z[0] != tool_z0 || r.part_tool_z[1] != tool_span;
    const Eigen::Matrix4f clip = proj * view;
    float x0 = 1e30f, y0 = 1e30f, x1 = -1e30f, y1 = -1e30f;
    bool ok = true;
    const float grow = 4.0f * g.half_size / kToolShadowSize;
    const auto column = [&](const DrawBox& box) {
      const Eigen::Vector3f reach = box.axes.cwiseAbs() * box.half_extent;
      const float lo_z = std::min(g.z, box.center.z() - reach.z());
      for (int k = 0; k < 8; ++k) {
        const Eigen::Vector4f p((k & 1) ? box.center.x() + reach.x() + grow : box.center.x() - reach.x() - grow,
                                (k & 2) ? box.center.y() + reach.y() + grow : box.center.y() - reach.y() - grow,
                                (k & 4) ? box.center.z() + reach.z() : lo_z, 1.0f);
        const Eigen::Vector4f c = clip * p;
        if (!(c.w() > 1e-6f)) {
          ok = false;
          return;
        }
        const float sx = (0.5f * c.x() / c.w() + 0.5f) * w, sy = (0.5f * c.y() / c.w() + 0.5f) * h;
        x0 = std::min(x0, sx);
        x1 = std::max(x1, sx);
        y0 = std::min(y0, sy);
        y1 = std::max(y1, sy);
      }
    };
    for (std::size_t k = 0; k < scene.boxes.size() && ok; ++k) {
      const DrawBox& now = scene.boxes[k];
      const DrawBox& was = r.part_boxes[k];
      const bool same = now.center == was.center && now.axes == was.axes && now.half_extent == was.half_extent &&
                        now.color == was.color;
      if (same && !all) continue;
      column(now);
      column(was);
    }
    // Two pixels more for rounding; the whole frame when it is most of it.
    px0 = std::max(0, static_cast<int>(std::floor(x0)) - 2);
    py0 = std::max(0, static_cast<int>(std::floor(y0)) - 2);
    px1 = std::min(w, static_cast<int>(std::ceil(x1)) + 2);
    py1 = std::min(h, static_cast<int>(std::ceil(y1)) + 2);
    part = ok && px1 > px0 && py1 > py0 &&
           static_cast<double>(px1 - px0) * (py1 - py0) < 0.6 * static_cast<double>(w) * h;
    if (ok && !(px1 > px0 && py1 > py0)) part = false;
  }
  if (part) keep_scene = true;
  if (scene_same) {
    if (r.image_holds_kept) {
      for (const std::array<int, 4>& q : r.overlay_rects) copy_texels(r.scene_texture, r.out_color, q[0], q[1], q[2], q[3]);
    } else {
      copy_texels(r.scene_texture, r.out_color, 0, 0, w, h);
    }
  } else {
    r.bind_out();  // the image's framebuffer, unless the samples' is bound next
    // The filter's reach: what it writes depends on the scene up to 13 pixels away.
    constexpr int kFilterReach = 14;
    const int fx0 = std::max(0, px0 - kFilterReach), fy0 = std::max(0, py0 - kFilterReach);
    const int fx1 = std::min(w, px1 + kFilterReach), fy1 = std::min(h, py1 + kFilterReach);
    if (part) {
      // The image holds the last picture but for the last overlay's tiles.
      if (r.image_holds_kept) {
        for (const std::array<int, 4>& q : r.overlay_rects) copy_texels(r.scene_texture, r.out_color, q[0], q[1], q[2], q[3]);
      } else {
        copy_texels(r.scene_texture, r.out_color, 0, 0, w, h);
      }
    }
    while (factor > 1 && !r.bind_samples(factor)) --factor;  // too large for GL: fewer samples
    if (filter && !r.bind_samples(1)) filter = false;
    glViewport(0, 0, w * factor, h * factor);
    if (part) {
      glEnable(GL_SCISSOR_TEST);
      glScissor(px0, py0, px1 - px0, py1 - py0);
    }
    clear_for_opaque(Eigen::Vector4f(scene.background.x(), scene.background.y(), scene.background.z(), 1.0f));

    // Boxes and meshes.
    glEnable(GL_CULL_FACE);
    glCullFace(GL_BACK);
    if (tri_count > 0) {
      bind_tris();
      if (tri_shaded > 0) {
        common(r.tri_tool_prog);
        glDrawArrays(GL_TRIANGLES, 0, tri_shaded);
      }
      if (tri_count > tri_shaded) {
        common(r.tri_prog);
        glDrawArrays(GL_TRIANGLES, tri_shaded, tri_count - tri_shaded);
      }
      unbind();
    }
    if (r.mesh_indices > 0) {
      bind_mesh();
      if (r.mesh_shaded > 0) {
        common(r.tri_tool_prog);
        draw_mesh(0, r.mesh_shaded);
      }
      if (r.mesh_indices > r.mesh_shaded) {
        common(r.tri_prog);
        draw_mesh(r.mesh_shaded, r.mesh_indices - r.mesh_shaded);
      }
      unbind();
    }
    glDisable(GL_CULL_FACE);

    // Spheres (impostors): four corners each.
    if (sphere_count > 0) {
      bind_spheres();
      if (sphere_shaded > 0) {
        common(r.sphere_tool_prog);
        draw_quads(0, sphere_shaded);
      }
      common(r.sphere_prog);
      draw_quads(sphere_shaded, sphere_count - sphere_shaded);
      unbind();
    }

    // The ground after the opaque objects, so its hidden fragments are rejected
    // before shading; not drawn from below.
    if (draw_ground) {
      common(r.ground_prog);
      glActiveTexture(GL_TEXTURE0);
      glBindTexture(GL_TEXTURE_2D, r.shadow_texture);
      glDrawArrays(GL_TRIANGLE_STRIP, 0, 4);
    }

    // Connections.
    if (!scene.lines.empty()) {
      glBindBuffer(GL_ARRAY_BUFFER, r.line_vbo);
      upload(GL_ARRAY_BUFFER, r.line_capacity, scene.lines.data(),
             scene.lines.size() * sizeof(DrawLineVertex));
      common(r.line_prog);
      glVertexAttribPointer(0, 3, GL_FLOAT, GL_FALSE, sizeof(DrawLineVertex), nullptr);
      glVertexAttribPointer(1, 4, GL_UNSIGNED_BYTE, GL_TRUE, sizeof(DrawLineVertex),
                            reinterpret_cast<void*>(offsetof(DrawLineVertex, color)));
      glEnableVertexAttribArray(0);
      glEnableVertexAttribArray(1);
      glDrawArrays(GL_LINES, 0, static_cast<GLsizei>(scene.lines.size()));
      unbind();
    }
    r.mark(part ? "scene, part" : "scene");

    if (part) glScissor(fx0, fy0, fx1 - fx0, fy1 - fy0);
    if (factor > 1) r.resolve(factor);
    if (filter) r.edge_filter();
    glDisable(GL_SCISSOR_TEST);
    if (factor > 1) r.mark("resolve");
    if (filter) r.mark("edge filter");
    if (keep_scene) {
      if (part) {
        copy_texels(r.out_color, r.scene_texture, fx0, fy0, fx1, fy1);
      } else {
        r.keep_scene_picture();
      }
      r.scene_key = r.key;
      r.scene_valid = true;
      r.part_boxes = scene.boxes;
      r.part_tool_z[0] = tool_z0;
      r.part_tool_z[1] = tool_span;
      r.mark("keep picture");
    } else if (!scene_keyable) {
      r.scene_valid = false;
    }
  }
  if (scene_same) r.mark("kept picture");
  r.image_holds_kept = scene_same || keep_scene;
  r.kept_is_last = keep_scene || (scene_same && r.kept_is_last);

  r.bind_out();
  glViewport(0, 0, w, h);  // the shadow passes leave theirs when the picture is kept
  r.draw_overlay(scene);
  unbind();
  r.mark("overlay");
  r.read_back();
  r.mark("read back");
  const GLenum err = glGetError();
  if (err != GL_NO_ERROR) {
    char code[16];
    std::snprintf(code, sizeof code, "0x%04x", err);
    throw RenderError(std::string("OpenGL error ") + code + " while drawing");
  }
  return r.image;
}

}  // namespace sculpt
