#pragma once
/// \file Output files written whole or not at all: a temporary file in the same folder,
/// flushed, checked, fsync'ed and renamed over the target. A failed write is a run-time
/// failure (exit 4), not bad input.
#include <stdexcept>
#include <string>

namespace rowfeed::tools {

/// A run-time failure outside the machine (I/O, a write that did not happen); main() turns it
/// into one line on stderr and exit code 4. The message names the file.
class WriteError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// Write `text` to `path` atomically: readers see the old file or the whole new one, never a
/// part. The new file gets the mode a plain create would give (0666 less the umask). Throws
/// WriteError("PATH: cannot write: REASON") and leaves no temporary file behind on failure.
/// A target that exists and is not a regular file (a device, a FIFO, /dev/stdout) is written
/// in place, every write checked: renaming over it would replace the device with a file.
void write_file_atomic(const std::string& path, const std::string& text);

}  // namespace rowfeed::tools
