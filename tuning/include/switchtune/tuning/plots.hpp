#pragma once
/// @file plots.hpp
/// Figures of a tuner run, drawn by gnuplot (Debian package gnuplot-nox)
/// from the CSV files in the results folder: pareto.{png,svg} (tracking vs
/// chattering: every evaluation, the front, the knee, the paper's gains),
/// tradeoff_gamma.{png,svg} and tradeoff_epsilon.{png,svg} (the sweeps) and
/// grid_{track,chatter}.{png,svg} (heat maps of the gamma-epsilon grid), one
/// panel per sensor setting. Each figure is drawn to a temporary name and
/// renamed, so a failure leaves no half-written figure.

#include <string>
#include <vector>

namespace switchtune::tuning {

struct PlotSpec {
  std::vector<std::string> sensors{"ideal"};     ///< sensor settings present in the files
  std::vector<double> sweep_epsilons, sweep_gammas;
};

/// `s` as one single-quoted POSIX shell word.
std::string shell_quote(const std::string& s);
/// Whether a gnuplot program is on PATH.
bool gnuplot_available();
/// Runs the gnuplot `commands` (no terminal or output set) twice, into
/// DIR/NAME.png (pngcairo) and DIR/NAME.svg, width x height pixels. Each figure
/// is drawn to a temporary name in DIR and renamed; the temporary script, log
/// and image are removed whatever happens. @returns false with `message` set
/// (gnuplot's first line of complaint, or the file system's reason) on failure.
bool draw_gnuplot_figure(const std::string& dir, const std::string& name, const std::string& commands, int width, int height,
                         std::string* message);

/// @returns false with `message` set if gnuplot is missing or fails (the data files stay).
bool draw_tuning_plots(const std::string& dir, const PlotSpec& spec, std::string* message);

}  // namespace switchtune::tuning
