#pragma once
// The accuracy figure (PNG, OpenCV): a top view (base x right, y up) and a side view (x right,
// z up) of the reconstructed cloud, each point coloured by its distance to the true surface
// (turbo colour map, 0 .. 2 tau, clipped), over the visible true surface in grey (grey showing
// through = truth the cloud missed); a colour bar in mm, a 50 mm scale bar and a title line.
//
// Contract: allocates; throws std::runtime_error naming the path when the PNG cannot be written.
#include <string>
#include <vector>

#include "pipeline/eval/accuracy_metrics.h"

namespace echosight {

void write_error_figure(const std::string& path, const std::string& title, const EvalCloud& cloud,
                        const std::vector<TruthPoint>& visible, double tau_m);

}  // namespace echosight
