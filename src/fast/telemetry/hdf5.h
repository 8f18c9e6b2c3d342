// Telemetry as HDF5 (fast run --telemetry-format hdf5), when the build has libhdf5 (Debian
// libhdf5-dev; Hdf5Built()). One file, one dataset per spacecraft at /<name>: a one-dimensional,
// extendible dataset of a compound type with one member per column, named as the CSV header names
// it (int64 time columns, then double value columns, in CSV order), chunked by 1024 rows and
// appended block by block as the run goes, the file flushed after each block. h5py reads it as a
// structured array: `h5py.File(p)["robot1"]["true_ns"]`. HDF5's own file is not safe against
// SIGKILL mid-write (the CSV files are); a stream that is finished, or stopped by SIGINT or SIGTERM,
// leaves a whole file.
#pragma once

#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "fast/core/error.h"
#include "fast/spacecraft/spacecraft.h"
#include "fast/telemetry/stream.h"
#include "fast/telemetry/telemetry.h"

namespace fast::telemetry {

bool Hdf5Built();
// The sink: `file` created (replacing one there) with a dataset per name, columns[k]'s columns.
// Without HDF5 in the build, an error that says so.
core::Result<std::unique_ptr<RowSink>> OpenHdf5Sink(const std::filesystem::path& file,
                                                    const std::vector<std::string>& names,
                                                    const std::vector<const spacecraft::Telemetry*>& columns);
// Feeds the digest with the datasets `names` of `file`, in order, as FormatCsv feeds it the CSV
// text of the same rows (so telemetry_sha256 does not depend on the format).
core::Status DigestHdf5File(const std::filesystem::path& file, const std::vector<std::string>& names,
                            Sha256& digest);

}  // namespace fast::telemetry
