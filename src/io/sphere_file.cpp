// Sphere lists ("x y z r" per line) and object state as CSV.
#include <sculpt/errors.h>
#include <sculpt/output_file.h>
#include <sculpt/sphere_file.h>

#include "text_file.h"

#include <charconv>
#include <cmath>
#include <cstdio>
#include <string>
#include <string_view>
#include <system_error>

namespace sculpt {
namespace {

bool is_space(char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\f' || c == '\v'; }

/// A field for a message: quoted and shortened.
std::string quote_field(std::string_view s) {
  constexpr std::size_t kMax = 32;
  std::string out = "'";
  out.append(s.substr(0, kMax));
  if (s.size() > kMax) out += "...";
  out += '\'';
  return out;
}

}  // namespace

SphereSet read_sphere_file(const std::string& path) {
  return parse_sphere_text(read_text_file(path, "sphere file"), path);
}

SphereSet parse_sphere_text(std::string_view text, const std::string& path) {
  static constexpr const char* kFieldNames[] = {"x", "y", "z", "r"};
  SphereSet set;
  std::string_view rest(text);
  if (rest.starts_with("\xEF\xBB\xBF")) rest.remove_prefix(3);  // UTF-8 byte order mark
  std::size_t line_number = 0;
  const auto fail = [&](std::size_t column, const std::string& what) {
    std::string message = path + ":" + std::to_string(line_number) + ":";
    if (column > 0) message += std::to_string(column) + ":";
    throw InputError(message + " " + what);
  };
  while (!rest.empty()) {
    ++line_number;
    const std::size_t end = rest.find('\n');
    std::string_view line = rest.substr(0, end);
    rest.remove_prefix(end == std::string_view::npos ? rest.size() : end + 1);
    if (const std::size_t hash = line.find('#'); hash != std::string_view::npos) {
      line = line.substr(0, hash);
    }
    double values[4];
    std::size_t count = 0;
    std::size_t pos = 0;
    for (;;) {
      while (pos < line.size() && is_space(line[pos])) ++pos;
      if (pos == line.size()) break;
      std::size_t field_end = pos;
      while (field_end < line.size() && !is_space(line[field_end])) ++field_end;
      const std::string_view field = line.substr(pos, field_end - pos);
      const std::size_t column = pos + 1;
      if (count == 4) {
        fail(column, "too many fields: expected 4 numbers \"x y z r\", found a fifth field " +
                         quote_field(field));
      }
      // from_chars rejects a leading '+'; accept it when a digit or '.' follows.
      std::string_view digits = field;
      if (digits.size() > 1 && digits[0] == '+' && digits[1] != '-' && digits[1] != '+') {
        digits.remove_prefix(1);
      }
      double v = 0.0;
      const auto [ptr, ec] = std::from_chars(digits.data(), digits.data() + digits.size(), v);
      const char* name = kFieldNames[count];
      if (ec == std::errc::result_out_of_range) {
        fail(column, std::string("field ") + name + " " + quote_field(field) +
                         " is out of the range of a double");
      }
      if (ec != std::errc() || ptr != digits.data() + digits.size()) {
        fail(column, std::string("field ") + name + " " + quote_field(field) + " is not a number");
      }
      if (!std::isfinite(v)) {
        fail(column, std::string("field ") + name + " " + quote_field(field) +
                         " is not finite (nan and inf are not allowed)");
      }
      if (count == 3 && v < 0.0) {
        fail(column, "radius " + quote_field(field) + " is negative; expected r >= 0");
      }
      values[count++] = v;
      pos = field_end;
    }
    if (count == 0) continue;  // blank or comment-only line
    if (count < 4) {
      fail(0, "too few fields: expected 4 numbers \"x y z r\", found " + std::to_string(count));
    }
    set.centers.emplace_back(values[0], values[1], values[2]);
    set.radii.push_back(values[3]);
  }
  if (set.centers.empty()) {
    throw InputError(path + ": no spheres; expected lines of 4 numbers \"x y z r\"");
  }
  return set;
}

void write_state_csv(const World& world, const std::string& path) {
  OutputFile out(path, "state CSV");
  out.write("id,x,y,z,vx,vy,vz\n");
  const ObjectStore& o = world.objects;
  for (Index i = 0; i < o.size() && !out.failed(); ++i) {
    const Vec3& p = o.position[i];
    const Vec3& v = o.velocity[i];
    out.print("%u,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g\n", static_cast<unsigned>(i), p.x(), p.y(), p.z(), v.x(),
              v.y(), v.z());
  }
  out.commit();
}

}  // namespace sculpt
