// What to draw, built from the world: spheres, boxes, lines, meshes, the
// ground and the overlay text. Building is apart from drawing (as MuJoCo's
// mjv_updateScene is apart from mjr_render): the world is only read, nothing
// here sees GL, and a DrawScene can be inspected by tests or drawn by any
// renderer. Buffers are reused from one build to the next.
#pragma once

#include <sculpt/image.h>
#include <sculpt/types.h>
#include <sculpt/world.h>

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <limits>
#include <string>
#include <vector>

namespace sculpt {

/// How material objects are coloured.
enum class ColorMode : std::uint8_t {
  kMaterial,  ///< each object in its material's colour
  kStrain,    ///< signed strain (L - l) / l of its most strained connection: blue compressed, red stretched
  kLoad,      ///< tension / tolerance of its most loaded connection: 0 green .. 1 (breaking) red
};

/// Marker bits of DrawSphere::color[3].
inline constexpr std::uint8_t kSphereFixed = 1;  ///< a fixed object: drawn with a dark ring

/// One sphere: 20 bytes, the renderer's instance layout.
struct DrawSphere {
  Eigen::Vector3f center;     ///< m
  float radius;               ///< m
  std::array<std::uint8_t, 4> color;  ///< rgb: linear albedo 0..255; [3]: marker bits (kSphereFixed)
};
static_assert(sizeof(DrawSphere) == 20, "DrawSphere is uploaded as is");

/// A solid box: a rigid group's bounding box (a manipulator, the wall).
struct DrawBox {
  Eigen::Vector3f center;       ///< m
  Eigen::Matrix3f axes;         ///< columns: the box's unit axes (orthonormal, right-handed)
  Eigen::Vector3f half_extent;  ///< m along each axis, > 0
  Eigen::Vector3f color;        ///< linear albedo, 0..1
  Index group = kNoGroup;       ///< the rigid group it stands for
};

/// A line end: two of them make a line (connections).
struct DrawLineVertex {
  Eigen::Vector3f position;            ///< m
  std::array<std::uint8_t, 4> color;   ///< linear rgb 0..255, alpha 255
};
static_assert(sizeof(DrawLineVertex) == 16, "DrawLineVertex is uploaded as is");

/// A vertex of the 2D overlay: three make a triangle drawn over everything
/// (selection outlines, force arrows, the axis gizmo, the legend's bar).
struct DrawOverlayVertex {
  Eigen::Vector2f pixel;               ///< x right, y down, pixels from the top left
  std::array<std::uint8_t, 4> color;   ///< sRGB 0..255 and alpha (255 opaque)
};
static_assert(sizeof(DrawOverlayVertex) == 12, "DrawOverlayVertex is uploaded as is");

/// Text at a place in the image, drawn over everything.
struct DrawLabel {
  Eigen::Vector2f pixel;                ///< top left of the text, pixels
  std::string text;                     ///< ASCII
  std::array<std::uint8_t, 4> color{235, 235, 230, 255};  ///< sRGB and alpha
  /// The renderer may move it clear of the text panel, the scene's
  /// `label_clear` rectangles and the labels placed before it (a force's
  /// value, which follows its arrow anywhere); fixed labels (the axes, the
  /// legend's) are drawn where they are asked, off the panel only.
  bool movable = false;
};

/// A rectangle of the image, pixels (min inclusive, max exclusive).
struct PixelRect {
  Eigen::Vector2f min = Eigen::Vector2f::Zero();
  Eigen::Vector2f max = Eigen::Vector2f::Zero();
};

/// Appends a line from a to b, `width` pixels wide, as two overlay triangles.
void overlay_line(std::vector<DrawOverlayVertex>& out, const Eigen::Vector2f& a, const Eigen::Vector2f& b,
                  float width, const std::array<std::uint8_t, 4>& color);
/// Appends an arrow from a to b: a shaft `width` wide and a head `head` pixels long.
void overlay_arrow(std::vector<DrawOverlayVertex>& out, const Eigen::Vector2f& a, const Eigen::Vector2f& b,
                   float width, float head, const std::array<std::uint8_t, 4>& color);
/// Appends an axis-aligned rectangle.
void overlay_rect(std::vector<DrawOverlayVertex>& out, const Eigen::Vector2f& min, const Eigen::Vector2f& max,
                  const std::array<std::uint8_t, 4>& color);

/// A triangle mesh (a surface of the material, when one exists).
struct DrawMesh {
  std::vector<Eigen::Vector3f> positions;  ///< m
  std::vector<Eigen::Vector3f> normals;    ///< unit, one per position
  std::vector<std::uint32_t> indices;      ///< three per triangle, counter-clockwise outside
  Eigen::Vector3f color{0.8f, 0.8f, 0.8f}; ///< linear albedo, 0..1
  /// 0: unknown, the renderer takes the mesh anew every frame. Otherwise a
  /// number that names this content: a mesh drawn again with the same
  /// version must have the same positions, normals, indices, colour and
  /// `closed`, and the renderer then reuses what it built from it (its
  /// vertex buffer, the blob shadows, the whole picture when nothing else
  /// changed). Give a new
  /// one (next_mesh_version) whenever the content changes.
  std::uint64_t version = 0;
  /// A closed surface, consistently wound (the skin): every vertical line
  /// crosses it going down as often as going up, so its blob shadow is drawn
  /// from the triangles that face down alone, at twice their strength (the
  /// same sum of layers, half the triangles to blend). Open meshes (an
  /// imported sheet) cast the shadow of all their triangles.
  bool closed = false;
};

/// A version (DrawMesh::version) no mesh has had before in this process (any thread).
std::uint64_t next_mesh_version();

/// The ground: a square grid under the scene that fades out at its edge.
struct DrawGround {
  bool enabled = true;
  float z = 0.0f;                             ///< height, m
  Eigen::Vector2f center = Eigen::Vector2f::Zero();  ///< m
  float half_size = 1.0f;                     ///< m
  float grid_step = 0.1f;                     ///< spacing of the grid lines, m
  bool shadows = true;                        ///< blob shadows straight below objects and boxes
};

/// Largest SceneOptions::supersample: samples per pixel side.
inline constexpr int kMaxSupersample = 4;
/// SceneOptions::supersample of pictures (render, frames, SceneOptions) unless asked otherwise (`--antialias`).
inline constexpr int kDefaultSupersample = 2;
/// SceneOptions::supersample of the live window unless asked otherwise: 2 costs about 4x the draw (docs/rendering.md).
inline constexpr int kWindowSupersample = 1;
/// SceneOptions::edge_filter of the live window unless asked otherwise: the filter costs a few ms (docs/rendering.md).
inline constexpr bool kWindowEdgeFilter = true;

/// Options of build_draw_scene.
struct SceneOptions {
  ColorMode color_mode = ColorMode::kMaterial;
  double strain_range = 0.05;   ///< |strain| drawn at full colour in kStrain, > 0
  bool connections = false;     ///< draw connections as lines (spheres shrink to ball_scale)
  float ball_scale = 0.35f;     ///< sphere radius factor while connections are drawn
  bool cull_hidden = true;      ///< skip objects walled in on every side by their neighbours
  bool rigid_boxes = true;      ///< rigid groups as solid boxes, not as their spheres
  bool material_spheres = true; ///< objects outside rigid groups as spheres (off: a surface mesh stands for them)
  bool overlay = true;          ///< the text overlay
  bool legend_line = true;      ///< with strain or load colouring, a text line saying what the colours mean (the window draws a bar instead)
  bool ground = true;           ///< the ground grid
  bool shadows = true;          ///< shadows straight down: blobs on the ground, the tools' on the material and each other
  int supersample = kDefaultSupersample;  ///< anti-aliasing: samples per pixel side, 1 (off) to kMaxSupersample; 2 draws 4 samples a pixel
  bool edge_filter = false;     ///< anti-aliasing by the edge filter, a pass over the image (with supersample 1 only)
};

/// Numbers of a run for the overlay; NaN for those that do not apply.
struct OverlayInfo {
  double real_time = 0.0;          ///< wall seconds since the run started
  double sim_real_ratio = std::numeric_limits<double>::quiet_NaN();  ///< simulated / real time
  double steps_per_second = std::numeric_limits<double>::quiet_NaN();  ///< update rate, steps per wall second
  double frames_per_second = std::numeric_limits<double>::quiet_NaN(); ///< frames written per wall second
  long long frame = -1;            ///< frame number, -1: none
};

/// Everything a renderer draws for one frame.
struct DrawScene {
  std::vector<DrawSphere> spheres;
  std::vector<DrawBox> boxes;
  std::vector<DrawLineVertex> lines;   ///< two vertices per line
  std::vector<DrawMesh> meshes;
  DrawGround ground;
  std::vector<std::string> text;       ///< overlay lines, top left, ASCII
  std::vector<DrawOverlayVertex> overlay;  ///< 2D triangles over everything (three vertices each)
  std::vector<DrawLabel> labels;       ///< text placed in the image
  std::vector<PixelRect> label_clear;  ///< where movable labels must not go (the colour legend)
  Eigen::Vector3f background{0.16f, 0.17f, 0.19f};  ///< sRGB clear colour, 0..1
  Box bounds;                          ///< of every object, radii included, m
  Index culled = 0;                    ///< objects skipped as hidden
  int supersample = 1;                 ///< samples per pixel side the scene is drawn at (SceneOptions::supersample)
  bool edge_filter = false;            ///< the edge filter over the image, when supersample is 1 (SceneOptions::edge_filter)
  bool tool_shadows = true;            ///< the boxes' shadows straight down on the material and the other boxes (SceneOptions::shadows)
};

/// Appends the colour scale of `options.color_mode` (strain or load; nothing
/// for material) as a bar with labels at the bottom right of a width x height image.
void append_color_legend(DrawScene& out, const SceneOptions& options, int width, int height);

/// Axis-aligned bounds of every object of `world`, radii included (a unit box
/// at the origin when the world is empty).
Box world_bounds(const World& world);

/// The ground for a scene of `bounds`: a little below its lowest point, a grid
/// with a round step (1, 2 or 5 times a power of ten) about 1/10 of its size.
DrawGround ground_for(const Box& bounds);

/// Builds DrawScenes from a world; keeps its scratch buffers between builds,
/// so building every frame of a run allocates little once warmed up.
class SceneBuilder {
 public:
  /// Fills `out` with what to draw for `world` (only read). The ground is kept
  /// as it is in `out` when keep_ground is true and out.ground.half_size > 0
  /// (so it stays put while objects fall); otherwise it is placed by
  /// ground_for. `info` may be null: no run numbers in the overlay.
  void build(const World& world, const SceneOptions& options, const OverlayInfo* info,
             DrawScene& out, bool keep_ground = false);

 private:
  void cull_hidden(const World& world);
  void compute_values(const World& world, ColorMode mode);
  void build_boxes(const World& world, DrawScene& out);

  std::vector<std::uint32_t> m_cover;   // (objects) bit per covered sample direction
  std::vector<float> m_value;           // (objects) strain or load of the colour mode
  std::vector<Index> m_group_offset;    // (groups + 1) CSR of rigid-group members
  std::vector<Index> m_group_members;   // (grouped objects)
  std::vector<Index> m_group_cursor;    // (groups)
};

/// The colour a material object is drawn with in kMaterial mode, as linear rgb
/// 0..255 (what DrawSphere::color holds).
std::array<std::uint8_t, 3> material_color8(const Material& m);

}  // namespace sculpt
