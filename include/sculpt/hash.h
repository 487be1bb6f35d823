// FNV-1a, 64 bits (Fowler, Noll, Vo): the one byte hash of sculpt, for the
// state hash that determinism is checked by (world.h) and for hash tables.
// Not for security: any bit of any value changes it, which is all it is for.
#pragma once

#include <cstddef>
#include <cstdint>

namespace sculpt {

/// FNV-1a 64 offset basis: the state before any byte.
inline constexpr std::uint64_t kFnvOffsetBasis = 14695981039346656037ull;
/// FNV-1a 64 prime.
inline constexpr std::uint64_t kFnvPrime = 1099511628211ull;

/// Folds `size` bytes at `data` into the FNV-1a state `h` (start from kFnvOffsetBasis).
inline void fnv1a_append(std::uint64_t& h, const void* data, std::size_t size) {
  const auto* bytes = static_cast<const unsigned char*>(data);
  for (std::size_t k = 0; k < size; ++k) {
    h ^= bytes[k];
    h *= kFnvPrime;
  }
}

/// FNV-1a 64 of `size` bytes at `data`.
inline std::uint64_t fnv1a(const void* data, std::size_t size) {
  std::uint64_t h = kFnvOffsetBasis;
  fnv1a_append(h, data, size);
  return h;
}

}  // namespace sculpt
