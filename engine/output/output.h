// The result files of apps/README.md: report.json, the per-point CSV, coverage.ply, and the
// pieces of run.json. Pure functions from results to bytes; the app stages them atomically.
#pragma once

#include <string>
#include <vector>

#include "engine/base/atomic_file.h"
#include "engine/coverage/evaluator.h"

namespace flashcov {

// report.json: results only, byte-identical for any thread count. `gradient` may be empty.
std::string ReportJson(const Scene& scene, const World& world,
                       const std::vector<SensorSpec>& sensors, const Evaluation& ev,
                       const std::vector<Vec6>& gradient);

// index,cx,cy,cz,nx,ny,nz,area,phi,coverage,best_sensor,k,gamma,psi,reason (file coordinates).
// `sensors` are the evaluated sensors (local frame, PlaceSensors): Γ and Ψ of each point's best
// sensor are recomputed from them.
std::string PerPointCsv(const Scene& scene, const World& world,
                        const std::vector<PlacedSensor>& sensors, const Evaluation& ev);
void PerPointCsv(const Scene& scene, const World& world, const std::vector<PlacedSensor>& sensors,
                 const Evaluation& ev, const OutputSet::Sink& sink);

// coverage.ply: unshared vertices (double, file coordinates), vertex colours, and coverage,
// k, best_sensor as vertex and face properties, binary little-endian.
std::string CoveragePly(const World& world, const Evaluation& ev);
void CoveragePly(const World& world, const Evaluation& ev, const OutputSet::Sink& sink);

// The colour of a coverage value in coverage.ply (and the heatmap's scale): `lo`..`hi` mapped
// through a perceptual ramp; uncovered points are grey.
void CoverageColour(double value, double lo, double hi, unsigned char rgb[3]);

}  // namespace flashcov
