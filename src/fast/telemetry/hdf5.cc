#include "fast/telemetry/hdf5.h"

#include <fmt/format.h>

#ifdef FAST_HAVE_HDF5
#include <hdf5.h>
#endif

#include <cstdint>
#include <cstring>
#include <utility>

namespace fast::telemetry {

namespace fs = std::filesystem;

#ifndef FAST_HAVE_HDF5

bool Hdf5Built() {
  return false;
}
core::Result<std::unique_ptr<RowSink>> OpenHdf5Sink(const fs::path& file, const std::vector<std::string>&,
                                                    const std::vector<const spacecraft::Telemetry*>&) {
  return core::Error{
      fmt::format("{}: HDF5 telemetry was not built (install libhdf5-dev: scripts/setup)", file.string())};
}
core::Status DigestHdf5File(const fs::path& file, const std::vector<std::string>&, Sha256&) {
  return core::Error{fmt::format("{}: HDF5 telemetry was not built", file.string())};
}

#else

namespace {

constexpr hsize_t kChunkRows = 1024;

// An HDF5 handle closed with its own close function.
class Handle {
 public:
  Handle() = default;
  Handle(hid_t id, herr_t (*close)(hid_t)) : id_(id), close_(close) {}
  Handle(Handle&& o) noexcept : id_(std::exchange(o.id_, H5I_INVALID_HID)), close_(o.close_) {}
  Handle& operator=(Handle&& o) noexcept {
    std::swap(id_, o.id_);
    std::swap(close_, o.close_);
    return *this;
  }
  ~Handle() {
    if (id_ >= 0 && close_) close_(id_);
  }
  hid_t get() const { return id_; }
  bool ok() const { return id_ >= 0; }
  herr_t Close() {
    const herr_t r = id_ >= 0 && close_ ? close_(id_) : 0;
    id_ = H5I_INVALID_HID;
    return r;
  }

 private:
  hid_t id_ = H5I_INVALID_HID;
  herr_t (*close_)(hid_t) = nullptr;
};

// The compound row type: nt int64 members then nv double members, 8 bytes each, packed.
Handle RowType(const std::vector<std::string>& names, std::size_t nt) {
  Handle t(H5Tcreate(H5T_COMPOUND, 8 * names.size()), H5Tclose);
  for (std::size_t c = 0; c < names.size() && t.ok(); ++c)
    if (H5Tinsert(t.get(), names[c].c_str(), 8 * c, c < nt ? H5T_NATIVE_INT64 : H5T_NATIVE_DOUBLE) < 0)
      return Handle();
  return t;
}

class Hdf5Sink final : public RowSink {
 public:
  ~Hdf5Sink() override { (void)Close(); }
  core::Status Open(const fs::path& file, const std::vector<std::string>& names,
                    const std::vector<const spacecraft::Telemetry*>& columns) {
    H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);  // errors come back as values, not printed
    path_ = file.string();
    file_ = Handle(H5Fcreate(path_.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT), H5Fclose);
    if (!file_.ok()) return core::Error{fmt::format("{}: cannot create the HDF5 file", path_)};
    for (std::size_t k = 0; k < names.size(); ++k) {
      Set s;
      s.name = names[k];
      s.nt = columns[k]->time_columns.size();
      std::vector<std::string> cols = columns[k]->time_columns;
      cols.insert(cols.end(), columns[k]->columns.begin(), columns[k]->columns.end());
      s.width = cols.size();
      s.type = RowType(cols, s.nt);
      const hsize_t dims = 0, maxdims = H5S_UNLIMITED, chunk = kChunkRows;
      Handle space(H5Screate_simple(1, &dims, &maxdims), H5Sclose);
      Handle dcpl(H5Pcreate(H5P_DATASET_CREATE), H5Pclose);
      if (!s.type.ok() || !space.ok() || !dcpl.ok() || H5Pset_chunk(dcpl.get(), 1, &chunk) < 0)
        return core::Error{fmt::format("{}: dataset /{}: cannot make its type", path_, s.name)};
      s.set = Handle(H5Dcreate2(file_.get(), ("/" + s.name).c_str(), s.type.get(), space.get(), H5P_DEFAULT,
                                dcpl.get(), H5P_DEFAULT),
                     H5Dclose);
      if (!s.set.ok()) return core::Error{fmt::format("{}: cannot create dataset /{}", path_, s.name)};
      sets_.push_back(std::move(s));
    }
    if (H5Fflush(file_.get(), H5F_SCOPE_LOCAL) < 0)
      return core::Error{fmt::format("{}: flush failed", path_)};
    return {};
  }
  core::Status Write(std::size_t k, const std::int64_t* times, std::size_t nt, const double* values,
                     std::size_t nv, std::size_t rows) override {
    Set& s = sets_.at(k);
    FAST_CHECK(nt == s.nt && nt + nv == s.width, "the dataset's columns");
    buf_.resize(rows * s.width * 8);
    for (std::size_t r = 0; r < rows; ++r) {
      std::memcpy(buf_.data() + r * s.width * 8, times + r * nt, nt * 8);
      std::memcpy(buf_.data() + (r * s.width + nt) * 8, values + r * nv, nv * 8);
    }
    const hsize_t start = s.rows, count = rows, size = s.rows + rows;
    if (H5Dset_extent(s.set.get(), &size) < 0)
      return core::Error{fmt::format("{}: dataset /{}: cannot extend to {} rows", path_, s.name, size)};
    Handle fspace(H5Dget_space(s.set.get()), H5Sclose);
    Handle mspace(H5Screate_simple(1, &count, nullptr), H5Sclose);
    if (!fspace.ok() || !mspace.ok() ||
        H5Sselect_hyperslab(fspace.get(), H5S_SELECT_SET, &start, nullptr, &count, nullptr) < 0 ||
        H5Dwrite(s.set.get(), s.type.get(), mspace.get(), fspace.get(), H5P_DEFAULT, buf_.data()) < 0)
      return core::Error{fmt::format("{}: dataset /{}: write failed (a full disk?)", path_, s.name)};
    s.rows = size;
    if (H5Fflush(file_.get(), H5F_SCOPE_LOCAL) < 0)
      return core::Error{fmt::format("{}: flush failed", path_)};
    return {};
  }
  core::Status Close() override {
    bool failed = false;
    for (auto& s : sets_) failed = s.set.Close() < 0 || s.type.Close() < 0 || failed;
    sets_.clear();
    if (file_.ok()) failed = file_.Close() < 0 || failed;
    if (failed) return core::Error{fmt::format("{}: closing the HDF5 file failed", path_)};
    return {};
  }

 private:
  struct Set {
    std::string name;
    std::size_t nt = 0, width = 0;
    hsize_t rows = 0;
    Handle type, set;
  };
  std::string path_;
  Handle file_;
  std::vector<Set> sets_;
  std::vector<unsigned char> buf_;
};

}  // namespace

bool Hdf5Built() {
  return true;
}

core::Result<std::unique_ptr<RowSink>> OpenHdf5Sink(
    const fs::path& file, const std::vector<std::string>& names,
    const std::vector<const spacecraft::Telemetry*>& columns) {
  FAST_CHECK(names.size() == columns.size(), "a dataset per telemetry");
  auto sink = std::make_unique<Hdf5Sink>();
  if (auto o = sink->Open(file, names, columns); !o.ok()) return o.error();
  return std::unique_ptr<RowSink>(std::move(sink));
}

core::Status DigestHdf5File(const fs::path& file, const std::vector<std::string>& names, Sha256& digest) {
  H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
  const std::string path = file.string();
  Handle f(H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT), H5Fclose);
  if (!f.ok()) return core::Error{fmt::format("{}: cannot open as HDF5", path)};
  for (const auto& name : names) {
    Handle set(H5Dopen2(f.get(), ("/" + name).c_str(), H5P_DEFAULT), H5Dclose);
    if (!set.ok()) return core::Error{fmt::format("{}: no dataset /{}", path, name)};
    Handle ftype(H5Dget_type(set.get()), H5Tclose);
    const int members = ftype.ok() ? H5Tget_nmembers(ftype.get()) : -1;
    if (members <= 0) return core::Error{fmt::format("{}: /{}: not a table of columns", path, name)};
    std::vector<std::string> cols;
    std::size_t nt = 0;
    for (int m = 0; m < members; ++m) {
      char* n = H5Tget_member_name(ftype.get(), static_cast<unsigned>(m));
      cols.emplace_back(n ? n : "");
      H5free_memory(n);
      if (H5Tget_member_class(ftype.get(), static_cast<unsigned>(m)) == H5T_INTEGER) {
        if (static_cast<std::size_t>(m) != nt)
          return core::Error{fmt::format("{}: /{}: an integer column after a value column", path, name)};
        ++nt;
      }
    }
    const std::size_t width = cols.size(), nv = width - nt;
    Handle mtype = RowType(cols, nt);
    Handle space(H5Dget_space(set.get()), H5Sclose);
    hsize_t rows = 0;
    if (!mtype.ok() || !space.ok() || H5Sget_simple_extent_dims(space.get(), &rows, nullptr) != 1)
      return core::Error{fmt::format("{}: /{}: not a one-dimensional table", path, name)};
    CsvDigester d(digest, path + ":/" + name);
    std::string text;
    for (std::size_t c = 0; c < width; ++c) text += (c ? "," : "") + cols[c];
    text += '\n';
    if (auto s = d.Line(text); !s.ok()) return s;
    std::vector<unsigned char> buf;
    std::vector<std::int64_t> times;
    std::vector<double> values;
    for (hsize_t at = 0; at < rows; at += 4096) {
      const hsize_t count = std::min<hsize_t>(4096, rows - at);
      buf.resize(count * width * 8);
      Handle fspace(H5Dget_space(set.get()), H5Sclose);
      Handle mspace(H5Screate_simple(1, &count, nullptr), H5Sclose);
      if (H5Sselect_hyperslab(fspace.get(), H5S_SELECT_SET, &at, nullptr, &count, nullptr) < 0 ||
          H5Dread(set.get(), mtype.get(), mspace.get(), fspace.get(), H5P_DEFAULT, buf.data()) < 0)
        return core::Error{fmt::format("{}: /{}: read failed", path, name)};
      times.resize(count * nt);
      values.resize(count * nv);
      for (hsize_t r = 0; r < count; ++r) {
        std::memcpy(times.data() + r * nt, buf.data() + r * width * 8, nt * 8);
        std::memcpy(values.data() + r * nv, buf.data() + (r * width + nt) * 8, nv * 8);
      }
      text.clear();
      FormatCsvRows(times.data(), nt, values.data(), nv, count, text);
      for (std::size_t from = 0, nl; (nl = text.find('\n', from)) != std::string::npos; from = nl + 1)
        if (auto s = d.Line(std::string_view(text).substr(from, nl + 1 - from)); !s.ok()) return s;
    }
  }
  return {};
}

#endif

}  // namespace fast::telemetry
