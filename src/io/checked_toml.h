// A TOML document read with checks: the reader under the scene loader.
//
// Every accessor checks the type and the range of what it reads and throws an
// InputError "SOURCE:LINE:COLUMN: KEY.PATH: what was expected, what was found";
// an unknown key gets a did-you-mean suggestion (edit distance) or the section
// it belongs to. It knows nothing of scenes: the schema (which keys, which
// ranges, what they mean) is scene_loader.cpp's. Internal to src/io (toml++).
#pragma once

#include <sculpt/errors.h>
#include <sculpt/names.h>
#include <sculpt/types.h>

#include <toml++/toml.h>

#include <cstddef>
#include <span>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

namespace sculpt {

/// Accepted interval of a number.
enum class Range { kFinite, kPositive, kNonNegative, kFraction, kUnit };

/// A number for a message: "%.10g", or nan, inf, -inf.
std::string format_number(double v);

/// A string for a message: quoted, shortened, control characters replaced.
std::string quote(std::string_view s);

/// What a node holds, for "got ..." in messages ("the string \"x\"", "an array of 2 elements").
std::string describe(const toml::node& n);

/// "name[i]", the path of an element.
std::string indexed(std::string_view name, std::size_t i);

/// A TOML document's checked accessors; `source` names the document in messages.
class CheckedToml {
 public:
  /// For a key that is unknown where it is written: the header of the section
  /// it belongs to ("[world]"), or "" when none has it.
  using SectionOf = std::string (*)(std::string_view key);

  /// `source` names the document in messages; `section_of` (may be null)
  /// tells where a misplaced key belongs.
  explicit CheckedToml(std::string source, SectionOf section_of = nullptr)
      : m_source(std::move(source)), m_section_of(section_of) {}

  /// The document's name, as given.
  const std::string& source() const { return m_source; }

  /// Parses `text`; a syntax error fails with toml++'s description and position.
  toml::table parse(std::string_view text) const;

  /// Throws InputError "SOURCE:LINE:COLUMN: PATH: what" (no position when `where` has none,
  /// no path when `path` is empty).
  [[noreturn]] void fail(const toml::source_region& where, const std::string& path,
                         const std::string& what) const;

  /// fail() at the position of `n`.
  [[noreturn]] void fail(const toml::node& n, const std::string& path, const std::string& what) const;

  /// Throws InputError "SOURCE: what", for the document as a whole.
  [[noreturn]] void fail_whole(const std::string& what) const;

  /// Rejects the key of `table` that is not in `known` and comes first in the file.
  /// The message suggests the closest known key (did you mean ...?), else the
  /// section the key belongs to (from the SectionOf hint), else lists `known`.
  void check_keys(const toml::table& table, const std::string& path,
                  std::span<const std::string_view> known) const;

  /// The tables of the array of tables `key` of root ([[key]]); empty when absent.
  std::vector<const toml::table*> table_array(const toml::table& root, std::string_view key) const;

  /// The value of a required key; fails naming the key when it is missing.
  const toml::node& require(const toml::table& t, std::string_view key, const std::string& path,
                            const std::string& expected) const;

  /// A finite number (integer or float) in `range`; `unit` and `alternative` go into the message.
  double number(const toml::node& n, const std::string& path, Range range,
                std::string_view unit = {}, std::string_view alternative = {}) const;

  /// An array of 3 numbers in `range`; `labels` names them in the message.
  Vec3 vec3(const toml::node& n, const std::string& path, std::string_view unit,
            Range range = Range::kFinite, std::string_view labels = "[x, y, z]") const;

  /// An integer in [min, max]; a float with no fraction gets a hint to drop its decimal point.
  long long integer(const toml::node& n, const std::string& path, long long min, long long max,
                    const std::string& expected) const;

  /// true or false.
  bool boolean(const toml::node& n, const std::string& path) const;

  /// A non-empty string.
  std::string string(const toml::node& n, const std::string& path) const;

  /// One of `choices`; returns its position.
  std::size_t choice(const toml::node& n, const std::string& path,
                     std::span<const std::string_view> choices) const;

  /// The enumerator named by string `n`, one of the names in its table (names.h).
  template <class Enum>
  Enum named(const toml::node& n, const std::string& path) const {
    std::vector<std::string_view> choices;
    for (const EnumName<Enum>& row : EnumNames<Enum>::kRows) choices.emplace_back(row.name);
    return EnumNames<Enum>::kRows[choice(n, path, choices)].value;
  }

 private:
  std::string m_source;
  SectionOf m_section_of = nullptr;
};

}  // namespace sculpt
