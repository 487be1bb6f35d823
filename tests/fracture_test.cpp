// Fracture, re-normalization and adhesion: a bar pulled apart past and below
// its tolerance, a bent cantilever that keeps (or loses) its shape, and two
// blocks that stick or bounce apart.
//
// Lattice facts used below (spacing s, bond stiffness k, axial strain e of a
// bar along z, lateral contraction neglected): a bond along the bar is
// stretched by s e; a face diagonal (offsets (1, 0, 1)) by s e / sqrt(2) to
// first order; a body diagonal by s e / sqrt(3); bonds within a layer not at
// all. So the bonds along the bar carry the largest tension, k s e, and they
// are the first to reach a tolerance t: at e* = t / (k s).
#include <sculpt/lattice.h>
#include <sculpt/stepper.h>
#include <sculpt/world.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <vector>

#include "check.h"

using namespace sculpt;

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

// Connected components over every object (fixed ones included), by union-find
// over world.connections; returns the component label of each object.
std::vector<Index> component_labels(const World& world) {
  std::vector<Index> parent(world.objects.size());
  std::iota(parent.begin(), parent.end(), Index{0});
  auto find = [&](Index x) {
    while (parent[x] != x) x = parent[x] = parent[parent[x]];
    return x;
  };
  for (Index c = 0; c < world.connections.size(); ++c) {
    const Index ra = find(world.connections.a[c]), rb = find(world.connections.b[c]);
    if (ra != rb) parent[std::max(ra, rb)] = std::min(ra, rb);
  }
  std::vector<Index> label(world.objects.size());
  for (Index i = 0; i < world.objects.size(); ++i) label[i] = find(i);
  return label;
}

Index component_count(const World& world) {
  std::vector<Index> label = component_labels(world);
  std::sort(label.begin(), label.end());
  return static_cast<Index>(std::unique(label.begin(), label.end()) - label.begin());
}

Index contact_count(const World& world) {
  Index n = 0;
  for (Index c = 0; c < world.connections.size(); ++c) {
    n += world.connections.kind[c] == ConnectionKind::kContact;
  }
  return n;
}

// ---------------------------------------------------------------------------
// A bar pulled at both ends.
//
// Bar: 3 x 3 x 12 objects, s = 1 cm, k = 1000 N/m, m = 1 g, tolerance
// t = 0.5 N: the bonds along the bar break at e* = t / (k s) = 0.05, i.e. when
// the 11 gaps have opened by a total of d* = 11 s e* = 5.5 mm. The two end
// layers are held (inverse mass 0) and moved apart at +-v along z. The pull
// is slow: the strain wave it starts has e = v / c with c = s sqrt(k_eff / m)
// ~ 20 m/s (k_eff ~ 4.3 k per column, from the bonds along the bar and the
// diagonals' projections), so for v = 1 cm/s the dynamic strain (5e-4) is 1%
// of e*: the bar is stretched quasi-statically.
// End effect: the held end layers cannot contract sideways while the layers
// next to them do, so the strain is not quite uniform near the ends (the
// Saint-Venant zone). Measured at 60% of d*: the bonds along the bar in the
// middle gaps carry k d / 11 to within 3%, and the largest tension, on the
// centre column's second gap, is about 14% above that. So the first break is
// expected between 0.8 d* and d*, and the peak tension below tolerance
// between 1.0 and 1.25 times k d / 11.
struct Bar {
  World world;
  std::vector<Index> bottom, top;  // end layers (held)
};

constexpr double kBarSpacing = 0.01, kBarK = 1000.0, kBarTolerance = 0.5, kBarMass = 1e-3;
constexpr int kBarLayers = 12;

Bar make_bar(double notch_tolerance) {
  Bar bar;
  World& w = bar.world;
  Material m;
  m.name = "bar";
  m.density = kBarMass / (kBarSpacing * kBarSpacing * kBarSpacing);
  m.stiffness = kBarK;
  m.bond_damping = 0.01;
  m.drag = 0.0;
  m.friction = 0.0;
  m.tolerance = kBarTolerance;
  w.materials.push_back(m);
  BlockDesc d;
  d.counts = {3, 3, kBarLayers};
  d.spacing = kBarSpacing;
  d.radius = 0.0055;
  add_block(w, d);
  w.settings.dt = 1e-4;  // auto dt would be 1.39e-4 (safety 0.5)
  for (Index i = 0; i < w.objects.size(); ++i) {
    const double z = w.objects.position[i].z();
    if (z < -0.05) bar.bottom.push_back(i);
    if (z > 0.05) bar.top.push_back(i);
  }
  // Optional notch: weaker bonds across the middle gap (layers 5 and 6).
  if (notch_tolerance < kBarTolerance) {
    for (Index c = 0; c < w.connections.size(); ++c) {
      const double za = w.objects.position[w.connections.a[c]].z();
      const double zb = w.objects.position[w.connections.b[c]].z();
      if (std::min(za, zb) < 0.0 && std::max(za, zb) > 0.0) w.connections.tolerance[c] = notch_tolerance;
    }
  }
  for (Index i : bar.bottom) w.objects.set_fixed(i, true);
  for (Index i : bar.top) w.objects.set_fixed(i, true);
  return bar;
}

void set_end_speed(Bar& bar, double v) {
  for (Index i : bar.bottom) bar.world.objects.velocity[i] = Vec3(0.0, 0.0, -v);
  for (Index i : bar.top) bar.world.objects.velocity[i] = Vec3(0.0, 0.0, v);
}

double bar_extension(const Bar& bar) {
  double zt = 0.0, zb = 0.0;
  for (Index i : bar.top) zt += bar.world.objects.position[i].z();
  for (Index i : bar.bottom) zb += bar.world.objects.position[i].z();
  return (zt - zb) / static_cast<double>(bar.top.size()) - (kBarLayers - 1) * kBarSpacing;
}

double max_tension(const World& w) {
  double t = -kInf;
  for (Index c = 0; c < w.connections.size(); ++c) {
    const double length = (w.objects.position[w.connections.a[c]] - w.objects.position[w.connections.b[c]]).norm();
    t = std::max(t, w.connections.stiffness[c] * (length - w.connections.rest_length[c]));
  }
  return t;
}

void test_bar_breaks_above_tolerance() {
  const double v = 0.01;
  const double d_star = (kBarLayers - 1) * kBarSpacing * kBarTolerance / (kBarK * kBarSpacing);
  Bar bar = make_bar(kInf);
  Stepper stepper(1);
  set_end_speed(bar, v);
  // Pull until the gaps have opened by 2 d* in total: well past the tolerance.
  double first_break_extension = -1.0;
  while (bar_extension(bar) < 2.0 * d_star) {
    stepper.step(bar.world);
    if (first_break_extension < 0.0 && stepper.counters().broken > 0) first_break_extension = bar_extension(bar);
  }
  // Stop and let the pieces settle.
  set_end_speed(bar, 0.0);
  for (int n = 0; n < 5000; ++n) stepper.step(bar.world);
  const std::vector<Index> label = component_labels(bar.world);
  const Index pieces = component_count(bar.world);
  std::printf("  bar above tolerance: first break at extension %.3f mm (d* = %.3f mm), %llu bonds broken, %u pieces\n",
              1e3 * first_break_extension, 1e3 * d_star,
              (unsigned long long)stepper.counters().broken, pieces);
  CHECK(first_break_extension > 0.0);
  CHECK(first_break_extension > 0.8 * d_star);  // not before the (end-zone) tolerance is reached
  CHECK(first_break_extension < 1.05 * d_star);
  CHECK(pieces == 2);
  CHECK(label[bar.bottom[0]] != label[bar.top[0]]);  // the ends are no longer joined
  // Each end layer holds together with its piece.
  for (Index i : bar.bottom) CHECK(label[i] == label[bar.bottom[0]]);
  for (Index i : bar.top) CHECK(label[i] == label[bar.top[0]]);
  CHECK(max_tension(bar.world) <= kBarTolerance);
}

// A notch (tolerance t/2 across the middle gap) fixes where and when: the
// middle bonds reach t/2 at half of d*, and nothing else comes near t.
void test_notched_bar_breaks_at_notch() {
  const double v = 0.01;
  const double notch = 0.5 * kBarTolerance;
  const double d_notch = (kBarLayers - 1) * kBarSpacing * notch / (kBarK * kBarSpacing);
  Bar bar = make_bar(notch);
  Stepper stepper(1);
  set_end_speed(bar, v);
  double first_break_extension = -1.0;
  while (bar_extension(bar) < 2.0 * d_notch) {
    stepper.step(bar.world);
    if (first_break_extension < 0.0 && stepper.counters().broken > 0) first_break_extension = bar_extension(bar);
  }
  set_end_speed(bar, 0.0);
  for (int n = 0; n < 5000; ++n) stepper.step(bar.world);
  const std::vector<Index> label = component_labels(bar.world);
  std::printf("  notched bar: first break at %.3f mm (predicted %.3f mm), %u pieces\n",
              1e3 * first_break_extension, 1e3 * d_notch, component_count(bar.world));
  CHECK_NEAR(first_break_extension / d_notch, 1.0, 0.1);
  CHECK(component_count(bar.world) == 2);
  // The split is at the notch: every object below z = 0 with the bottom end.
  for (Index i = 0; i < bar.world.objects.size(); ++i) {
    const bool below = bar.world.objects.position[i].z() < 0.0;
    CHECK(label[i] == (below ? label[bar.bottom[0]] : label[bar.top[0]]));
  }
}

// Below the tolerance: stretch slowly to 60% of d* (bulk bond tension 0.6 t),
// then hold. The dynamic overshoot on stopping is of order v / c ~ 1% of e*,
// and the end zone adds about 14%, so the largest tension stays near 0.7 t
// and nothing breaks.
void test_bar_holds_below_tolerance() {
  const double v = 0.01;
  const double d_star = (kBarLayers - 1) * kBarSpacing * kBarTolerance / (kBarK * kBarSpacing);
  Bar bar = make_bar(kInf);
  Stepper stepper(1);
  set_end_speed(bar, v);
  double peak = -kInf;
  while (bar_extension(bar) < 0.6 * d_star) {
    stepper.step(bar.world);
    peak = std::max(peak, max_tension(bar.world));
  }
  set_end_speed(bar, 0.0);
  for (int n = 0; n < 5000; ++n) {
    stepper.step(bar.world);
    peak = std::max(peak, max_tension(bar.world));
  }
  // Quasi-static tension of the bonds along the bar in the middle gap (the
  // bulk, away from the ends), against k d / 11.
  const World& w = bar.world;
  const double nominal = kBarK * bar_extension(bar) / (kBarLayers - 1);
  double middle = 0.0;
  int middle_bonds = 0;
  for (Index c = 0; c < w.connections.size(); ++c) {
    const Vec3& pa = w.objects.position[w.connections.a[c]];
    const Vec3& pb = w.objects.position[w.connections.b[c]];
    const bool along = std::fabs(w.connections.rest_length[c] - kBarSpacing) < 1e-12 &&
                       std::fabs(pa.z() - pb.z()) > 0.5 * kBarSpacing;
    if (along && std::min(pa.z(), pb.z()) < 0.0 && std::max(pa.z(), pb.z()) > 0.0) {
      middle += w.connections.stiffness[c] * ((pa - pb).norm() - w.connections.rest_length[c]);
      ++middle_bonds;
    }
  }
  CHECK(middle_bonds == 9);
  middle /= std::max(middle_bonds, 1);
  std::printf("  bar below tolerance: extension %.3f mm, middle-gap tension %.4f N (k d/11 = %.4f N), peak %.4f N (t = %.2f N), broken %llu\n",
              1e3 * bar_extension(bar), middle, nominal, peak, kBarTolerance,
              (unsigned long long)stepper.counters().broken);
  CHECK(stepper.counters().broken == 0);
  CHECK(component_count(bar.world) == 1);
  CHECK(peak < kBarTolerance);
  CHECK_NEAR(middle / nominal, 1.0, 0.05);  // the quasi-static analysis holds in the bulk
  CHECK(peak >= nominal && peak < 1.25 * nominal);  // end-zone concentration, bounded
}

// ---------------------------------------------------------------------------
// Re-normalization. A cantilever (10 x 3 x 3, its -x face held) sags under
// gravity; drag settles it. renormalize() makes the sagged shape the rest
// shape: with gravity then removed there is no force left, so it stays bent.
// Without renormalize() the bonds pull it back to the straight rest shape.
struct Cantilever {
  World world;
  std::vector<Index> tip;  // free end layer
};

Cantilever make_cantilever() {
  Cantilever c;
  World& w = c.world;
  Material m;
  m.name = "clay";
  m.stiffness = 1000.0;
  m.bond_damping = 0.02;
  m.drag = 0.01;  // decay rate d / m = 10 / s
  m.tolerance = kInf;
  w.materials.push_back(m);
  BlockDesc d;
  d.counts = {10, 3, 3};
  d.spacing = 0.01;
  d.radius = 0.0055;
  d.fixed_faces = kFaceMinX;
  add_block(w, d);
  w.settings.gravity = Vec3(0.0, 0.0, -9.81);
  w.settings.dt = 1e-4;
  for (Index i = 0; i < w.objects.size(); ++i) {
    if (w.objects.position[i].x() > 0.04) c.tip.push_back(i);
  }
  return c;
}

double tip_z(const Cantilever& c) {
  double z = 0.0;
  for (Index i : c.tip) z += c.world.objects.position[i].z();
  return z / static_cast<double>(c.tip.size());
}

void test_renormalize_keeps_shape() {
  for (bool recast : {true, false}) {
    Cantilever c = make_cantilever();
    const double z_straight = tip_z(c);
    Stepper stepper(1);
    for (int n = 0; n < 20000; ++n) stepper.step(c.world);  // 2 s: sagged and settled
    const double bent = z_straight - tip_z(c);
    if (recast) {
      const Index changed = renormalize(c.world);
      CHECK(changed == c.world.connections.size());
      CHECK(elastic_energy(c.world) < 1e-20);
    }
    c.world.settings.gravity = Vec3::Zero();
    stepper.reset();
    for (int n = 0; n < 20000; ++n) stepper.step(c.world);
    const double after = z_straight - tip_z(c);
    std::printf("  cantilever %s renormalize: tip sag %.3f mm under gravity, %.3f mm after removing it (%.1f%%)\n",
                recast ? "with" : "without", 1e3 * bent, 1e3 * after, 100.0 * after / bent);
    CHECK(bent > 1e-3);  // a visible bend (more than 1 mm)
    if (recast) {
      CHECK(after > 0.8 * bent);
    } else {
      CHECK(after < 0.2 * bent);
    }
  }
}

// renormalize(world, &box) changes exactly the connections with both ends in
// the box, and sets their rest length to the current length.
void test_renormalize_region() {
  Cantilever c = make_cantilever();
  Stepper stepper(1);
  for (int n = 0; n < 5000; ++n) stepper.step(c.world);  // bent: lengths differ from rest
  World& w = c.world;
  const std::vector<double> before = w.connections.rest_length;
  Box box;
  box.min = Vec3(-1.0, -1.0, -1.0);
  box.max = Vec3(0.0, 1.0, 1.0);  // the half of the bar at x <= 0
  Index inside = 0, straddling = 0;
  for (Index k = 0; k < w.connections.size(); ++k) {
    const bool a_in = box.contains(w.objects.position[w.connections.a[k]]);
    const bool b_in = box.contains(w.objects.position[w.connections.b[k]]);
    inside += a_in && b_in;
    straddling += a_in != b_in;
  }
  CHECK(inside > 0 && straddling > 0 && inside < w.connections.size());
  const Index changed = renormalize(w, &box);
  CHECK(changed == inside);
  for (Index k = 0; k < w.connections.size(); ++k) {
    const Vec3& pa = w.objects.position[w.connections.a[k]];
    const Vec3& pb = w.objects.position[w.connections.b[k]];
    if (box.contains(pa) && box.contains(pb)) {
      CHECK(w.connections.rest_length[k] == (pa - pb).norm());
    } else {
      CHECK(w.connections.rest_length[k] == before[k]);
    }
  }
  // Some connection inside did change (the bar is bent there).
  bool any_changed = false;
  for (Index k = 0; k < w.connections.size(); ++k) any_changed = any_changed || w.connections.rest_length[k] != before[k];
  CHECK(any_changed);
}

// ---------------------------------------------------------------------------
// Adhesion. Two free 3x3x3 blocks meet at 2 x 5 cm/s. The contacts they make
// are compressed, then stretched as the blocks rebound. With a high contact
// tolerance (10 N, while the rebound tension is of order
// k v / w_contact ~ 0.1 N) the contacts hold and the blocks stay joined; with
// tolerance 0 a contact breaks as soon as it is stretched, and the blocks
// bounce apart.
struct Pair {
  World world;
  BlockRange left, right;
};

Pair make_two_blocks(double contact_tolerance) {
  Pair p;
  World& w = p.world;
  Material m;
  m.name = contact_tolerance > 0.0 ? "sticky" : "slick";
  m.stiffness = 1000.0;
  m.bond_damping = 0.05;  // damping ratio ~0.1 per contact: the joined pair settles within 1 s
  m.tolerance = contact_tolerance;
  w.materials.push_back(m);
  BlockDesc d;
  d.counts = {3, 3, 3};
  d.spacing = 0.01;
  d.radius = 0.0055;
  d.center = Vec3(-0.016, 0.0, 0.0);
  d.velocity = Vec3(0.05, 0.0, 0.0);
  p.left = add_block(w, d);
  d.center = Vec3(0.016, 0.0, 0.0);
  d.velocity = Vec3(-0.05, 0.0, 0.0);
  p.right = add_block(w, d);
  for (Index c = 0; c < w.connections.size(); ++c) w.connections.tolerance[c] = kInf;  // lattice: unbreakable
  w.settings.dt = 1e-4;
  return p;
}

double block_vx(const World& w, const BlockRange& r) {
  double v = 0.0;
  for (Index i = r.first; i < r.first + r.count; ++i) v += w.objects.velocity[i].x();
  return v / r.count;
}

void test_adhesion() {
  for (double tolerance : {10.0, 0.0}) {
    Pair p = make_two_blocks(tolerance);
    Stepper stepper(1);
    for (int n = 0; n < 10000; ++n) stepper.step(p.world);  // 1 s
    const double rel_v = block_vx(p.world, p.right) - block_vx(p.world, p.left);
    std::printf("  adhesion tolerance %.0f N: contacts made %llu, broken %llu, left %u; %u components; relative vx %.4f m/s (was -0.1)\n",
                tolerance, (unsigned long long)stepper.counters().created,
                (unsigned long long)stepper.counters().broken, contact_count(p.world),
                count_components(p.world), rel_v);
    CHECK(stepper.counters().created > 0);
    if (tolerance > 0.0) {
      CHECK(count_components(p.world) == 1);
      CHECK(contact_count(p.world) > 0);
      CHECK(std::fabs(rel_v) < 0.01);  // moving together
    } else {
      CHECK(count_components(p.world) == 2);
      CHECK(contact_count(p.world) == 0);
      CHECK(rel_v > 0.02);  // moving apart
    }
  }
}

}  // namespace

int main() {
  RUN_TEST(test_bar_breaks_above_tolerance);
  RUN_TEST(test_notched_bar_breaks_at_notch);
  RUN_TEST(test_bar_holds_below_tolerance);
  RUN_TEST(test_renormalize_keeps_shape);
  RUN_TEST(test_renormalize_region);
  RUN_TEST(test_adhesion);
  return check_exit_code();
}
