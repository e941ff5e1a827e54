#include "dlsd/io/number_rows.hpp"

#include <fstream>
#include <sstream>

#include "dlsd/error.hpp"

namespace dlsd::io {

std::vector<std::vector<double>> read_number_rows(const std::string& path, const std::string& what) {
  const std::string prefix = what.empty() ? "" : what + ": ";
  std::ifstream f(path);
  if (!f) fail(ErrorKind::Input, prefix + "cannot read " + path);
  std::vector<std::vector<double>> rows;
  std::string line;
  while (std::getline(f, line)) {
    if (line.empty() || line[0] == '#') continue;
    std::istringstream is(line);
    std::vector<double> r;
    for (double v; is >> v;) r.push_back(v);
    if (!is.eof()) fail(ErrorKind::Input, prefix + "non-numeric row in " + path + ": " + line);
    if (!r.empty()) rows.push_back(std::move(r));
  }
  return rows;
}

}  // namespace dlsd::io
