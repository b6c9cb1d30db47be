// An array that either owns its elements (a std::vector, as training builds them) or views
// elements that live elsewhere, such as a memory-mapped template DB whose bulk arrays are read
// in place, so that processes that load the same file share one copy. The owner of a view's
// memory must outlive it (the template DB keeps its mapping alive with the templates). Any
// mutation of a view first copies it into an owned vector.
#pragma once

#include <algorithm>
#include <cstddef>
#include <span>
#include <vector>

namespace cascade {

template <typename T>
class SharedArray {
 public:
  SharedArray() = default;
  SharedArray(std::vector<T> owned) : owned_(std::move(owned)) { Point(); }  // NOLINT
  // A view of n elements at `data` (not owned).
  static SharedArray View(const T* data, size_t n) {
    SharedArray a;
    a.data_ = data;
    a.size_ = n;
    a.view_ = true;
    return a;
  }

  SharedArray(const SharedArray& other) { *this = other; }
  SharedArray(SharedArray&& other) noexcept { *this = std::move(other); }
  SharedArray& operator=(const SharedArray& other) {
    if (this == &other) return *this;
    if (other.view_) {
      TakeView(other);
    } else {
      owned_ = other.owned_;
      view_ = false;
      Point();
    }
    return *this;
  }
  SharedArray& operator=(SharedArray&& other) noexcept {
    if (this == &other) return *this;
    if (other.view_) {
      TakeView(other);
    } else {
      owned_ = std::move(other.owned_);
      view_ = false;
      Point();
    }
    other.clear();
    return *this;
  }
  SharedArray& operator=(std::vector<T> owned) {
    owned_ = std::move(owned);
    view_ = false;
    Point();
    return *this;
  }

  friend bool operator==(const SharedArray& a, const SharedArray& b) requires requires(const T& x) {
    x == x;
  }
  { return std::equal(a.begin(), a.end(), b.begin(), b.end()); }

  bool is_view() const { return view_; }
  size_t size() const { return size_; }
  bool empty() const { return size_ == 0; }
  const T* data() const { return data_; }
  const T* begin() const { return data_; }
  const T* end() const { return data_ + size_; }
  const T& operator[](size_t i) const { return data_[i]; }
  const T& front() const { return data_[0]; }
  const T& back() const { return data_[size_ - 1]; }
  operator std::span<const T>() const { return {data_, size_}; }  // NOLINT
  std::vector<T> ToVector() const { return std::vector<T>(begin(), end()); }

  // Element access is const only, so that reading a view never copies it. Set copies a view into
  // an owned vector first.
  void Set(size_t i, const T& v) {
    Own();
    owned_[i] = v;
  }
  void clear() {
    owned_.clear();
    view_ = false;
    Point();
  }
  void assign(size_t n, const T& v) {
    owned_.assign(n, v);
    view_ = false;
    Point();
  }

 private:
  void Own() {
    if (view_) {
      owned_.assign(data_, data_ + size_);
      view_ = false;
      Point();
    }
  }
  void Point() {
    data_ = owned_.data();
    size_ = owned_.size();
  }
  void TakeView(const SharedArray& other) {
    owned_.clear();
    data_ = other.data_;
    size_ = other.size_;
    view_ = true;
  }

  std::vector<T> owned_;
  const T* data_ = nullptr;
  size_t size_ = 0;
  bool view_ = false;
};

}  // namespace cascade
