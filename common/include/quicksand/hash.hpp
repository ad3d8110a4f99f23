// Hashes used by the protocol and the journal (docs/protocol.md, docs/journal.md).
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>

namespace qs {

// FNV-1a, 64 bit, over bytes: the config hash of Hello ("fnv1a64:" + 16 lower-case hex digits).
std::uint64_t fnv1a64(const void* data, std::size_t size);
std::string config_hash_string(std::string_view bytes);

// Frame digest of the journal's HEADERS mode: fast, 8 bytes at a time (see docs/journal.md for
// the exact definition, so another implementation can check it).
std::uint64_t frame_digest(const void* data, std::size_t size);

}  // namespace qs
