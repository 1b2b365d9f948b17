#pragma once
// Raw binary encoding for checkpoints: the exact bits of every value, so a restart
// continues bit for bit. Checkpoints are for the same build and machine. The reader never
// trusts a size: every vector's length is checked against the bytes left before allocating.
#include <cstdint>
#include <cstring>
#include <memory>
#include <stdexcept>
#include <string>
#include <string_view>
#include <type_traits>
#include <vector>

namespace pileflow::dem {

class ByteWriter {
 public:
  template <class T>
  void put(const T& value) {
    static_assert(std::is_trivially_copyable_v<T>);
    out_.append(reinterpret_cast<const char*>(&value), sizeof(T));
  }
  template <class T, class Allocator>
  void put_vector(const std::vector<T, Allocator>& values) {
    put<std::uint64_t>(values.size());
    if (!values.empty()) {
      out_.append(reinterpret_cast<const char*>(values.data()), values.size() * sizeof(T));
    }
  }
  void put_string(std::string_view s) {
    put<std::uint64_t>(s.size());
    out_.append(s);
  }
  std::string take() { return std::move(out_); }

 private:
  std::string out_;
};

class ByteReader {
 public:
  explicit ByteReader(std::string_view in) : in_(in) {}
  template <class T>
  T get() {
    static_assert(std::is_trivially_copyable_v<T>);
    need(sizeof(T));
    T value;
    std::memcpy(&value, in_.data() + at_, sizeof(T));
    at_ += sizeof(T);
    return value;
  }
  template <class T, class Allocator = std::allocator<T>>
  std::vector<T, Allocator> get_vector() {
    const auto size = get<std::uint64_t>();
    if (size > (in_.size() - at_) / (sizeof(T) ? sizeof(T) : 1)) fail();
    std::vector<T, Allocator> values(size);
    if (size) std::memcpy(values.data(), in_.data() + at_, size * sizeof(T));
    at_ += size * sizeof(T);
    return values;
  }
  // Reads a vector written by put_vector into `out`, whatever its element and allocator.
  template <class V>
  void get_vector_into(V& out) {
    out = get_vector<typename V::value_type, typename V::allocator_type>();
  }
  std::string get_string() {
    const auto size = get<std::uint64_t>();
    need(size);
    std::string s(in_.substr(at_, size));
    at_ += size;
    return s;
  }
  // A flag written as a bool: any byte but 0 or 1 is corrupt (never loaded into a bool).
  bool get_bool() {
    const auto byte = get<std::uint8_t>();
    if (byte > 1) fail();
    return byte == 1;
  }
  // A count that sizes a container the caller fills item by item: refused unless it is at
  // most `limit` (what the caller knows it can be) before anything is allocated.
  std::uint64_t get_count(std::uint64_t limit) {
    const auto count = get<std::uint64_t>();
    if (count > limit) throw std::runtime_error("checkpoint is corrupt (a count of " + std::to_string(count) +
                                                " where at most " + std::to_string(limit) + " is possible)");
    return count;
  }
  std::size_t remaining() const { return in_.size() - at_; }
  bool done() const { return at_ == in_.size(); }

 private:
  void need(std::size_t bytes) const {
    if (bytes > in_.size() - at_) fail();
  }
  [[noreturn]] static void fail() { throw std::runtime_error("checkpoint is truncated or corrupt"); }
  std::string_view in_;
  std::size_t at_ = 0;
};

}  // namespace pileflow::dem
