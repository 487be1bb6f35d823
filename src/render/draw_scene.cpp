// Scene building: the world (only read) to spheres, boxes, lines, ground and
// overlay text. No GL here.
//
// Hidden objects. Fill rate is what limits a software rasteriser, and most of
// a lattice is inside it. An object is skipped when, in each of 26 sample
// directions (the faces, edges and corners of a cube), one of its connected
// neighbours lies within 40 degrees and near enough to touch or nearly touch
// (centre distance < 1.6 times the radii's sum). A full lattice neighbourhood
// of any orientation covers every direction within about 30 degrees, so its
// interior objects are skipped; an object on a face has no neighbour within
// 60 degrees of the sample direction nearest its outward normal, so it is
// kept. What can be lost is a sliver seen through the tiny gaps of the
// lattice at grazing angles.
#include <sculpt/draw_scene.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <cstring>

namespace sculpt {
namespace {

constexpr float kCoverCos = 0.766f;       // cos 40 degrees
constexpr double kCoverReach = 1.6;       // neighbour centre distance / radii sum
constexpr std::uint32_t kAllDirections = 0x7FFFFFFu & ~(1u << 13);

// Sample direction q = (i+1)*9 + (j+1)*3 + (k+1) for (i, j, k) in {-1,0,1}^3
// without (0,0,0) (q = 13); the opposite direction is 26 - q.
struct SampleDirections {
  float dir[27][3];
  SampleDirections() {
    for (int i = -1; i <= 1; ++i)
      for (int j = -1; j <= 1; ++j)
        for (int k = -1; k <= 1; ++k) {
          const int q = (i + 1) * 9 + (j + 1) * 3 + (k + 1);
          const float n = std::sqrt(static_cast<float>(i * i + j * j + k * k));
          dir[q][0] = n > 0 ? i / n : 0.0f;
          dir[q][1] = n > 0 ? j / n : 0.0f;
          dir[q][2] = n > 0 ? k / n : 0.0f;
        }
  }
};
const SampleDirections kSamples;

std::uint8_t to8(float v) {
  return static_cast<std::uint8_t>(std::lround(std::clamp(v, 0.0f, 1.0f) * 255.0f));
}

Eigen::Vector3f lerp3(const Eigen::Vector3f& a, const Eigen::Vector3f& b, float t) {
  return a + (b - a) * t;
}

// Diverging map for strain in [-1, 1] (of the full-scale range): blue, grey, red.
Eigen::Vector3f strain_color(float s) {
  s = std::clamp(s, -1.0f, 1.0f);
  const Eigen::Vector3f blue(0.05f, 0.2f, 0.9f), mid(0.75f, 0.75f, 0.75f), red(0.9f, 0.06f, 0.04f);
  return s < 0 ? lerp3(mid, blue, -s) : lerp3(mid, red, s);
}

// Sequential map for load in [0, 1]: green, yellow, red.
Eigen::Vector3f load_color(float v) {
  v = std::clamp(v, 0.0f, 1.0f);
  const Eigen::Vector3f green(0.05f, 0.45f, 0.12f), yellow(0.95f, 0.75f, 0.05f), red(0.9f, 0.03f, 0.03f);
  return v < 0.5f ? lerp3(green, yellow, 2.0f * v) : lerp3(yellow, red, 2.0f * v - 1.0f);
}

double nice_step(double approx) {
  if (!(approx > 0.0) || !std::isfinite(approx)) return 1.0;
  const double p = std::pow(10.0, std::floor(std::log10(approx)));
  const double m = approx / p;
  return (m < 1.5 ? 1.0 : m < 3.5 ? 2.0 : m < 7.5 ? 5.0 : 10.0) * p;
}

}  // namespace

std::uint64_t next_mesh_version() {
  static std::atomic<std::uint64_t> last{0};
  return ++last;
}

std::array<std::uint8_t, 3> material_color8(const Material& m) {
  return {to8(m.color.x()), to8(m.color.y()), to8(m.color.z())};
}

Box world_bounds(const World& world) {
  const ObjectStore& o = world.objects;
  if (o.size() == 0) return Box{Vec3::Constant(-0.5), Vec3::Constant(0.5)};
  Box b{Vec3::Constant(1e300), Vec3::Constant(-1e300)};
  for (Index i = 0; i < o.size(); ++i) {
    const Vec3 r = Vec3::Constant(o.radius[i]);
    b.min = b.min.cwiseMin(o.position[i] - r);
    b.max = b.max.cwiseMax(o.position[i] + r);
  }
  return b;
}

DrawGround ground_for(const Box& bounds) {
  const Vec3 size = bounds.max - bounds.min;
  const double extent = std::max({size.x(), size.y(), size.z(), 1e-6});
  DrawGround g;
  g.z = static_cast<float>(bounds.min.z() - 0.08 * extent);
  g.center = Eigen::Vector2f(static_cast<float>(0.5 * (bounds.min.x() + bounds.max.x())),
                             static_cast<float>(0.5 * (bounds.min.y() + bounds.max.y())));
  g.half_size = static_cast<float>(0.5 * std::max(size.x(), size.y()) + 0.9 * extent);
  g.grid_step = static_cast<float>(nice_step(extent / 8.0));
  return g;
}

void SceneBuilder::cull_hidden(const World& world) {
  const ObjectStore& o = world.objects;
  const ConnectionStore& c = world.connections;
  m_cover.assign(o.size(), 0u);
  for (Index k = 0; k < c.size(); ++k) {
    const Index a = c.a[k], b = c.b[k];
    const Vec3 d = o.position[b] - o.position[a];
    const double len = d.norm();
    if (!(len > 0.0) || len > kCoverReach * (o.radius[a] + o.radius[b])) continue;
    const float dx = static_cast<float>(d.x() / len), dy = static_cast<float>(d.y() / len),
                dz = static_cast<float>(d.z() / len);
    std::uint32_t bits_a = 0, bits_b = 0;
    for (int q = 0; q < 13; ++q) {  // the other 13 directions are the opposites
      const float s = dx * kSamples.dir[q][0] + dy * kSamples.dir[q][1] + dz * kSamples.dir[q][2];
      if (s > kCoverCos) {
        bits_a |= 1u << q;
        bits_b |= 1u << (26 - q);
      } else if (s < -kCoverCos) {
        bits_a |= 1u << (26 - q);
        bits_b |= 1u << q;
      }
    }
    m_cover[a] |= bits_a;
    m_cover[b] |= bits_b;
  }
}

void SceneBuilder::compute_values(const World& world, ColorMode mode) {
  const ObjectStore& o = world.objects;
  const ConnectionStore& c = world.connections;
  m_value.assign(o.size(), 0.0f);
  for (Index k = 0; k < c.size(); ++k) {
    const Index a = c.a[k], b = c.b[k];
    const double len = (o.position[b] - o.position[a]).norm();
    float v = 0.0f;
    if (mode == ColorMode::kStrain) {
      v = c.rest_length[k] > 0.0 ? static_cast<float>((len - c.rest_length[k]) / c.rest_length[k])
                                 : 0.0f;
      if (std::abs(v) > std::abs(m_value[a])) m_value[a] = v;
      if (std::abs(v) > std::abs(m_value[b])) m_value[b] = v;
    } else {
      const double tension = c.stiffness[k] * (len - c.rest_length[k]);
      const double t = c.tolerance[k];
      v = tension <= 0.0 ? 0.0f : t > 0.0 ? static_cast<float>(tension / t) : 1.0f;
      m_value[a] = std::max(m_value[a], v);
      m_value[b] = std::max(m_value[b], v);
    }
  }
}

void SceneBuilder::build_boxes(const World& world, DrawScene& out) {
  const ObjectStore& o = world.objects;
  const Index groups = static_cast<Index>(world.group_names.size());
  Index max_group = groups;
  for (Index g : o.group) {
    if (g != kNoGroup) max_group = std::max(max_group, g + 1);
  }
  m_group_offset.assign(max_group + 1, 0);
  for (Index g : o.group) {
    if (g != kNoGroup) ++m_group_offset[g + 1];
  }
  for (Index g = 0; g < max_group; ++g) m_group_offset[g + 1] += m_group_offset[g];
  m_group_members.resize(m_group_offset[max_group]);
  m_group_cursor.assign(m_group_offset.begin(), m_group_offset.end() - 1);
  for (Index i = 0; i < o.size(); ++i) {
    if (o.group[i] != kNoGroup) m_group_members[m_group_cursor[o.group[i]]++] = i;
  }

  for (Index g = 0; g < max_group; ++g) {
    const Index* first = m_group_members.data() + m_group_offset[g];
    const Index count = m_group_offset[g + 1] - m_group_offset[g];
    if (count == 0) continue;
    // The group's frame from its lattice: the direction to the nearest
    // member, then to the nearest member across it; world axes otherwise.
    const Vec3 p0 = o.position[first[0]];
    Vec3 u1 = Vec3::Zero(), u2 = Vec3::Zero();
    double best = 1e300;
    for (Index m = 1; m < count; ++m) {
      const Vec3 d = o.position[first[m]] - p0;
      const double n2 = d.squaredNorm();
      if (n2 > 0.0 && n2 < best) {
        best = n2;
        u1 = d / std::sqrt(n2);
      }
    }
    Eigen::Matrix3d axes = Eigen::Matrix3d::Identity();
    if (best < 1e300) {
      best = 1e300;
      for (Index m = 1; m < count; ++m) {
        const Vec3 d = o.position[first[m]] - p0;
        const double n2 = d.squaredNorm();
        if (n2 > 0.0 && n2 < best && std::abs(d.dot(u1)) < 0.3 * std::sqrt(n2)) {
          best = n2;
          u2 = d;
        }
      }
      if (best == 1e300) {  // a row: any axis across it
        u2 = std::abs(u1.x()) < 0.9 ? Vec3::UnitX() : Vec3::UnitY();
      }
      u2 = (u2 - u2.dot(u1) * u1).normalized();
      const Vec3 u3 = u1.cross(u2);
      // Order the axes like the world's (each column nearest its world axis,
      // pointing the same way) so an axis-aligned group gets the identity.
      Vec3 cand[3] = {u1, u2, u3};
      bool used[3] = {false, false, false};
      for (int axis = 0; axis < 3; ++axis) {
        int pick = -1;
        for (int k = 0; k < 3; ++k) {
          if (!used[k] && (pick < 0 || std::abs(cand[k][axis]) > std::abs(cand[pick][axis]))) pick = k;
        }
        used[pick] = true;
        axes.col(axis) = cand[pick][axis] < 0 ? Vec3(-cand[pick]) : cand[pick];
      }
      axes.col(2) = axes.col(0).cross(axes.col(1));
    }
    Vec3 lo = Vec3::Constant(1e300), hi = Vec3::Constant(-1e300);
    for (Index m = 0; m < count; ++m) {
      const Index i = first[m];
      const Vec3 local = axes.transpose() * (o.position[i] - p0);
      lo = lo.cwiseMin(local - Vec3::Constant(o.radius[i]));
      hi = hi.cwiseMax(local + Vec3::Constant(o.radius[i]));
    }
    DrawBox box;
    box.center = (p0 + axes * (0.5 * (lo + hi))).cast<float>();
    box.axes = axes.cast<float>();
    box.half_extent = (0.5 * (hi - lo)).cast<float>();
    box.color = world.materials[o.material[first[0]]].color;
    box.group = g;
    out.boxes.push_back(box);
  }
}

void SceneBuilder::build(const World& world, const SceneOptions& options, const OverlayInfo* info,
                         DrawScene& out, bool keep_ground) {
  const ObjectStore& o = world.objects;
  const ConnectionStore& c = world.connections;
  out.spheres.clear();
  out.boxes.clear();
  out.lines.clear();
  out.text.clear();
  out.overlay.clear();
  out.labels.clear();
  out.culled = 0;
  out.bounds = world_bounds(world);
  if (!(keep_ground && out.ground.half_size > 0.0f)) out.ground = ground_for(out.bounds);
  // A simulated floor is drawn where it is: the grid is the plane that holds the material.
  if (world.settings.floor.enabled) out.ground.z = static_cast<float>(world.settings.floor.height);
  out.ground.enabled = options.ground;
  out.ground.shadows = options.shadows;
  out.tool_shadows = options.shadows;
  out.supersample = std::clamp(options.supersample, 1, kMaxSupersample);
  out.edge_filter = options.edge_filter && out.supersample == 1;

  const float scale = options.connections ? options.ball_scale : 1.0f;
  const auto drawn_as_box = [&](Index i) { return options.rigid_boxes && o.group[i] != kNoGroup; };
  // Whether any object is drawn as a sphere: with the skin and the tools as
  // boxes none is, and the culling and the colours (a pass over every
  // connection each) would be thrown away.
  bool any_sphere = false;
  for (Index i = 0; i < o.size() && !any_sphere; ++i) {
    any_sphere = !drawn_as_box(i) && (options.material_spheres || o.group[i] != kNoGroup);
  }
  const bool cull = options.cull_hidden && !options.connections && any_sphere;
  if (cull) cull_hidden(world);
  const bool by_value = options.color_mode != ColorMode::kMaterial && any_sphere;
  if (by_value) compute_values(world, options.color_mode);

  out.spheres.reserve(o.size());
  for (Index i = 0; i < o.size(); ++i) {
    if (drawn_as_box(i)) continue;
    if (!options.material_spheres && o.group[i] == kNoGroup) continue;
    if (cull && m_cover[i] == kAllDirections) {
      ++out.culled;
      continue;
    }
    DrawSphere s;
    s.center = o.position[i].cast<float>();
    s.radius = static_cast<float>(o.radius[i]) * scale;
    if (!by_value) {
      const auto m = material_color8(world.materials[o.material[i]]);
      s.color = {m[0], m[1], m[2], 0};
    } else {
      const Eigen::Vector3f col = options.color_mode == ColorMode::kStrain
                                      ? strain_color(m_value[i] / static_cast<float>(options.strain_range))
                                      : load_color(m_value[i]);
      s.color = {to8(col.x()), to8(col.y()), to8(col.z()), 0};
    }
    if (o.fixed[i]) s.color[3] |= kSphereFixed;
    out.spheres.push_back(s);
  }
  if (options.rigid_boxes) build_boxes(world, out);

  if (options.connections) {
    out.lines.reserve(2 * static_cast<std::size_t>(c.size()));
    for (Index k = 0; k < c.size(); ++k) {
      const Index a = c.a[k], b = c.b[k];
      if (drawn_as_box(a) && drawn_as_box(b)) continue;
      Eigen::Vector3f col(0.85f, 0.85f, 0.8f);
      const double len = (o.position[b] - o.position[a]).norm();
      if (options.color_mode == ColorMode::kStrain && c.rest_length[k] > 0.0) {
        col = strain_color(static_cast<float>((len - c.rest_length[k]) / c.rest_length[k] /
                                              options.strain_range));
      } else if (options.color_mode == ColorMode::kLoad) {
        const double tension = c.stiffness[k] * (len - c.rest_length[k]);
        col = load_color(tension <= 0.0 ? 0.0f
                         : c.tolerance[k] > 0.0 ? static_cast<float>(tension / c.tolerance[k])
                                                : 1.0f);
      }
      const std::array<std::uint8_t, 4> c8{to8(col.x()), to8(col.y()), to8(col.z()), 255};
      out.lines.push_back({o.position[a].cast<float>(), c8});
      out.lines.push_back({o.position[b].cast<float>(), c8});
    }
  }

  if (options.overlay) {
    char line[160];
    if (info != nullptr && info->frame >= 0) {
      std::snprintf(line, sizeof line, "t %.4f s   frame %lld   real %.2f s", world.time, info->frame,
                    info->real_time);
    } else {
      std::snprintf(line, sizeof line, "t %.4f s   step %llu", world.time,
                    static_cast<unsigned long long>(world.step_count));
    }
    out.text.emplace_back(line);
    std::snprintf(line, sizeof line, "objects %u   connections %u", o.size(), c.size());
    out.text.emplace_back(line);
    if (info != nullptr) {
      const auto num = [](double v, const char* fmt, char* buf, std::size_t n) {
        if (std::isfinite(v)) std::snprintf(buf, n, fmt, v);
        else std::snprintf(buf, n, "-");
        return buf;
      };
      char r[32], u[32], f[32];
      std::snprintf(line, sizeof line, "sim/real %s   update %s steps/s   %s frames/s",
                    num(info->sim_real_ratio, "%.3g", r, sizeof r),
                    num(info->steps_per_second, "%.0f", u, sizeof u),
                    num(info->frames_per_second, "%.1f", f, sizeof f));
      out.text.emplace_back(line);
    }
    if (options.legend_line && options.color_mode == ColorMode::kStrain) {
      std::snprintf(line, sizeof line, "colour: strain, blue -%g%% .. grey 0 .. red +%g%%",
                    100.0 * options.strain_range, 100.0 * options.strain_range);
      out.text.emplace_back(line);
    } else if (options.legend_line && options.color_mode == ColorMode::kLoad) {
      out.text.emplace_back("colour: tension/tolerance, green 0 .. yellow 0.5 .. red 1 (breaks)");
    }
  }
}

void overlay_line(std::vector<DrawOverlayVertex>& out, const Eigen::Vector2f& a, const Eigen::Vector2f& b,
                  float width, const std::array<std::uint8_t, 4>& color) {
  Eigen::Vector2f d = b - a;
  const float len = d.norm();
  if (!(len > 0.0f)) return;
  d /= len;
  const Eigen::Vector2f n = Eigen::Vector2f(-d.y(), d.x()) * (0.5f * width);
  const Eigen::Vector2f q[4] = {a - n, a + n, b + n, b - n};
  for (const int k : {0, 1, 2, 0, 2, 3}) out.push_back(DrawOverlayVertex{q[k], color});
}

void overlay_arrow(std::vector<DrawOverlayVertex>& out, const Eigen::Vector2f& a, const Eigen::Vector2f& b,
                   float width, float head, const std::array<std::uint8_t, 4>& color) {
  Eigen::Vector2f d = b - a;
  const float len = d.norm();
  if (!(len > 0.0f)) return;
  d /= len;
  const float h = std::min(head, len);
  const Eigen::Vector2f base = b - d * h;
  overlay_line(out, a, base, width, color);
  const Eigen::Vector2f n(-d.y(), d.x());
  out.push_back(DrawOverlayVertex{b, color});
  out.push_back(DrawOverlayVertex{base + n * (0.45f * h), color});
  out.push_back(DrawOverlayVertex{base - n * (0.45f * h), color});
}

void overlay_rect(std::vector<DrawOverlayVertex>& out, const Eigen::Vector2f& min, const Eigen::Vector2f& max,
                  const std::array<std::uint8_t, 4>& color) {
  const Eigen::Vector2f q[4] = {min, {max.x(), min.y()}, max, {min.x(), max.y()}};
  for (const int k : {0, 1, 2, 0, 2, 3}) out.push_back(DrawOverlayVertex{q[k], color});
}

void append_color_legend(DrawScene& out, const SceneOptions& options, int width, int height) {
  if (options.color_mode == ColorMode::kMaterial) return;
  const bool strain = options.color_mode == ColorMode::kStrain;
  const float scale = std::clamp(std::round(height / 400.0f), 1.0f, 6.0f);
  const float bar_w = 0.25f * width, bar_h = 8.0f * scale;
  const Eigen::Vector2f at(width - bar_w - 12.0f * scale, height - bar_h - 24.0f * scale);
  const int pieces = 32;
  for (int k = 0; k < pieces; ++k) {
    const float t = (k + 0.5f) / pieces;
    const Eigen::Vector3f lin = strain ? strain_color(2.0f * t - 1.0f) : load_color(t);
    const std::array<std::uint8_t, 4> c{static_cast<std::uint8_t>(255.0f * std::sqrt(lin.x())),
                                        static_cast<std::uint8_t>(255.0f * std::sqrt(lin.y())),
                                        static_cast<std::uint8_t>(255.0f * std::sqrt(lin.z())), 255};
    overlay_rect(out.overlay, at + Eigen::Vector2f(bar_w * k / pieces, 0.0f),
                 at + Eigen::Vector2f(bar_w * (k + 1) / pieces + 0.5f, bar_h), c);
  }
  char lo[32], hi[32];
  if (strain) {
    std::snprintf(lo, sizeof lo, "-%g%%", 100.0 * options.strain_range);
    std::snprintf(hi, sizeof hi, "+%g%%", 100.0 * options.strain_range);
  } else {
    std::snprintf(lo, sizeof lo, "0");
    std::snprintf(hi, sizeof hi, "1 breaks");
  }
  const float below = at.y() + bar_h + 3.0f * scale;
  out.labels.push_back(DrawLabel{Eigen::Vector2f(at.x(), below), lo});
  out.labels.push_back(DrawLabel{Eigen::Vector2f(at.x() + 0.5f * bar_w - 3.0f * scale, below), strain ? "0" : "0.5"});
  out.labels.push_back(DrawLabel{Eigen::Vector2f(at.x() + bar_w - 8.0f * scale * static_cast<float>(std::strlen(hi)) * 0.7f, below), hi});
  out.labels.push_back(DrawLabel{Eigen::Vector2f(at.x(), at.y() - 11.0f * scale),
                                 strain ? "strain (L - l) / l" : "tension / tolerance"});
  // The bar with its title and numbers: no force value is drawn over it.
  out.label_clear.push_back(PixelRect{Eigen::Vector2f(at.x() - 2.0f * scale, at.y() - 13.0f * scale),
                                      Eigen::Vector2f(at.x() + bar_w + 2.0f * scale, below + 10.0f * scale)});
}

}  // namespace sculpt
