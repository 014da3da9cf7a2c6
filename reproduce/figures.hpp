#pragma once
// Figures and tables of `reproduce`: CSV extraction from the run files, gnuplot
// scripts, and the little CSV reader the report uses to read every number it
// prints from the result files.
#include <map>
#include <string>
#include <vector>

namespace switchtune::reproduce {

/// A CSV file held as columns by header name (all values as text).
struct Csv {
  std::vector<std::string> header;
  std::vector<std::vector<std::string>> rows;
  int col(const std::string& name) const;  ///< -1 if absent
  double num(std::size_t row, const std::string& name) const;
  std::string text(std::size_t row, const std::string& name) const;
};
/// @throws std::runtime_error naming the file if unreadable or ragged.
Csv read_csv(const std::string& path);
std::string read_file(const std::string& path);

/// `columns` of `trace` (a Csv), every row, as CSV text.
std::string extract(const Csv& trace, const std::vector<std::string>& columns);

struct Marker {
  double t;
  bool is_switch;  ///< constraint switch (else reference event)
};
/// Switch and reference-event times from an events.csv.
std::vector<Marker> markers_of(const Csv& events);

/// One time-series panel: columns of a CSV file against t.
struct Series {
  std::string column, title;
  bool dashed = false;
  std::string file;  ///< CSV file of this series; empty = the figure's
};
struct Panel {
  std::string title, ylabel;
  std::vector<Series> series;
  std::vector<Marker> markers;  ///< this panel's own markers (if non-empty, instead of the figure's)
};
/// A gnuplot script drawing `panels` stacked (one below the other) from
/// `csv_file` (in the figure's folder), with the event markers as vertical
/// lines (switches solid red, reference events dotted grey) and optional
/// labels (t, y in graph units, text).
struct Label {
  double t, y_graph;
  std::string text;
};
std::string timeseries_script(const std::string& csv_file, const std::vector<Panel>& panels, const std::vector<Marker>& markers,
                              const std::vector<Label>& labels = {});

/// Run gnuplot on `script` in `dir`, writing `name`.png and `name`.svg via temporary names.
/// @returns false with `message` set on failure.
bool draw(const std::string& dir, const std::string& name, const std::string& script, int width, int height, std::string* message);

}  // namespace switchtune::reproduce
