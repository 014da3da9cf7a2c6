// scenario_docs: regenerate the field tables of docs/scenario.md from the one
// table of scenario fields (src/io/scenario.cpp). `--check` only reports.
// Exit codes: 0 up to date / rewritten, 1 out of date (--check), 2 bad input, 4 I/O.
#include <CLI/CLI.hpp>

#include <fstream>
#include <iostream>
#include <sstream>

#include "switchtune/io/output.hpp"
#include "switchtune/io/scenario.hpp"

int main(int argc, char** argv) {
  CLI::App app{"Regenerate the scenario field tables of docs/scenario.md"};
  std::string path = "docs/scenario.md";
  bool check = false;
  app.add_option("file", path, "the markdown file with the markers");
  app.add_flag("--check", check, "exit 1 if the file is out of date, change nothing");
  CLI11_PARSE(app, argc, argv);
  try {
    std::ifstream in(path);
    if (!in) {
      std::cerr << "scenario_docs: " << path << ": cannot open\n";
      return 4;
    }
    std::stringstream ss;
    ss << in.rdbuf();
    const std::string now = ss.str(), want = switchtune::splice_scenario_field_tables(now);
    if (now == want) return 0;
    if (check) {
      std::cerr << "scenario_docs: " << path << ": out of date; run scenario_docs " << path << "\n";
      return 1;
    }
    const auto slash = path.find_last_of('/');
    const std::string dir = slash == std::string::npos ? "." : path.substr(0, slash);
    switchtune::write_files_atomically(dir, {{path.substr(slash + 1), want}});
    std::cerr << "scenario_docs: rewrote " << path << "\n";
    return 0;
  } catch (const switchtune::InputError& e) {
    std::cerr << "scenario_docs: " << path << ": " << e.what() << "\n";
    return 2;
  } catch (const std::exception& e) {
    std::cerr << "scenario_docs: " << path << ": " << e.what() << "\n";
    return 4;
  }
}
