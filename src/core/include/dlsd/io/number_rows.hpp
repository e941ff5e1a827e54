// Text files of whitespace-separated numbers, one row per line: the reference dumps in
// ../shared/data/*-reference and the York Urban annotations. Empty lines and lines starting with
// '#' are skipped.
#pragma once

#include <string>
#include <vector>

namespace dlsd::io {

// The numeric rows of `path`. Throws dlsd::Error(Input) naming the file when it cannot be read or
// a row holds something that is not a number (`what` prefixes the message, e.g. "York Urban").
std::vector<std::vector<double>> read_number_rows(const std::string& path, const std::string& what = "");

}  // namespace dlsd::io
