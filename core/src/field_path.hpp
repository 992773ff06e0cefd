// A field's path in a JSON document (`lights[3].spot_cutoff`), for the
// codec's errors. Private to the codec (core/src).
#pragma once

#include <cstddef>
#include <string>
#include <string_view>

namespace fflight::codec {

// Spelt out only when an error names it: reading a valid job builds no
// strings. A child points at its parent, so it lives within the parent's
// scope (a call's arguments).
class field_path {
  public:
    field_path(const char* name) : key_(name) {}
    field_path(std::string_view name) : key_(name) {}
    field_path(const std::string& name) : key_(name) {}
    field_path member(std::string_view key) const { return {this, key, no_index}; }
    field_path at(std::size_t index) const { return {this, {}, index}; }
    std::string str() const {
        std::string s = parent_ ? parent_->str() : std::string();
        if (index_ != no_index) return s + "[" + std::to_string(index_) + "]";
        return s.empty() ? std::string(key_) : s + "." + std::string(key_);
    }

  private:
    static constexpr std::size_t no_index = static_cast<std::size_t>(-1);
    field_path(const field_path* parent, std::string_view key, std::size_t index)
        : parent_(parent), key_(key), index_(index) {}
    const field_path* parent_ = nullptr;
    std::string_view key_;
    std::size_t index_ = no_index;
};

}  // namespace fflight::codec
