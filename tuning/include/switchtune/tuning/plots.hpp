#pragma once
/// @file plots.hpp
/// Figures of a tuner run, drawn by gnuplot (Debian package gnuplot-nox)
/// from the CSV files in the results folder: pareto.{png,svg} (tracking vs
/// chattering: every evaluation, the front, the knee, the paper's gains),
/// tradeoff_gamma.{png,svg} and tradeoff_epsilon.{png,svg} (the sweeps) and
/// grid_{track,chatter}.{png,svg} (heat maps of the gamma-epsilon grid), one
/// panel per sensor setting, drawn by io's draw_gnuplot_figure (plot.hpp).

#include <string>
#include <vector>

#include "switchtune/io/plot.hpp"

namespace switchtune::tuning {

struct PlotSpec {
  std::vector<std::string> sensors{"ideal"};     ///< sensor settings present in the files
  std::vector<double> sweep_epsilons, sweep_gammas;
};

/// @returns false with `message` set if gnuplot is missing or fails (the data files stay).
bool draw_tuning_plots(const std::string& dir, const PlotSpec& spec, std::string* message);

}  // namespace switchtune::tuning
