#include "quicksand/buffer.hpp"

namespace qs {

Buffer::Buffer(std::vector<std::uint8_t> bytes) {
  auto owner = std::make_shared<std::vector<std::uint8_t>>(std::move(bytes));
  data_ = owner->data();
  size_ = owner->size();
  owner_ = std::move(owner);
}

Buffer::Buffer(std::string bytes) {
  auto owner = std::make_shared<std::string>(std::move(bytes));
  data_ = reinterpret_cast<const std::uint8_t*>(owner->data());
  size_ = owner->size();
  owner_ = std::move(owner);
}

Buffer Buffer::copy_of(const void* data, std::size_t size) {
  const auto* p = static_cast<const std::uint8_t*>(data);
  return Buffer(std::vector<std::uint8_t>(p, p + size));
}

}  // namespace qs
