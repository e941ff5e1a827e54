#include <CLI/CLI.hpp>
#include <algorithm>
#include <cctype>
#include <cstdio>
#include <iostream>

#include "command.hpp"
#include "dlsd/error.hpp"
#include "dlsd/log.hpp"

namespace dlsd::cli {
std::vector<CommandInfo>& registry() {
  static std::vector<CommandInfo> r;
  return r;
}

namespace {

bool ident_char(char c) {
  return std::isalnum(static_cast<unsigned char>(c)) || c == '_';
}

// The libraries name their options as C++ fields ("max_lines must be >= 0"); a user of the
// CLI knows them as flags. Each long flag --a-b of the command that failed maps to the field
// a_b; a whole-word occurrence is rewritten when the word has an underscore or is followed by
// " must" or " =" (so that plain words of a message, like "weights", stay as they are).
std::string with_flag_names(std::string msg, const CLI::App& sub) {
  for (const CLI::Option* o : sub.get_options()) {
    for (const std::string& ln : o->get_lnames()) {
      std::string field = ln;
      std::replace(field.begin(), field.end(), '-', '_');
      const std::string flag = "--" + ln;
      for (std::size_t at = msg.find(field); at != std::string::npos; at = msg.find(field, at)) {
        const std::size_t end = at + field.size();
        const bool word = (at == 0 || (!ident_char(msg[at - 1]) && msg[at - 1] != '-')) &&
                          (end == msg.size() || !ident_char(msg[end]));
        const bool named = field.find('_') != std::string::npos || msg.compare(end, 5, " must") == 0 ||
                           msg.compare(end, 2, " =") == 0;
        if (word && named) {
          msg.replace(at, field.size(), flag);
          at += flag.size();
        } else {
          at = end;
        }
      }
    }
  }
  return msg;
}

}  // namespace
}  // namespace dlsd::cli

int main(int argc, char** argv) {
  using namespace dlsd;
  // The libraries' messages (dlsd/log.hpp), one line each on stderr. One write per line, so that
  // lines of concurrent threads do not interleave.
  set_log_callback([](LogLevel, const std::string& m) { std::fputs((m + "\n").c_str(), stderr); });
  CLI::App app{"DeepLSD-VK: line segment detection and refinement with deep image gradients"};
  app.set_version_flag("--version", std::string("deeplsd ") + DLSD_VERSION);
  app.require_subcommand(1);
  auto& cmds = cli::registry();
  std::sort(cmds.begin(), cmds.end(), [](auto& a, auto& b) { return a.name < b.name; });
  std::vector<std::pair<CLI::App*, cli::Runner>> runners;
  for (auto& c : cmds) {
    CLI::App* sub = app.add_subcommand(c.name, c.help);
    runners.emplace_back(sub, c.setup(*sub));
  }
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int rc = app.exit(e);
    return rc == 0 ? 0 : 1;
  }
  const CLI::App* current = nullptr;
  try {
    for (auto& [sub, run] : runners)
      if (sub->parsed()) {
        current = sub;
        return run();
      }
  } catch (const Error& e) {
    const std::string msg = e.kind() == ErrorKind::Usage && current ? cli::with_flag_names(e.what(), *current)
                                                                    : std::string(e.what());
    std::cerr << "deeplsd: error: " << msg << "\n";
    return e.exit_code();
  } catch (const std::exception& e) {
    std::cerr << "deeplsd: internal error: " << e.what() << "\n";
    return 4;
  }
  return 1;
}
