// The result files of apps/README.md: report.json, the per-point CSV, coverage.ply, and the
// pieces of run.json. Pure functions from results to bytes; the app stages them atomically.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "engine/base/atomic_file.h"
#include "engine/base/json.h"
#include "engine/base/progress.h"
#include "engine/coverage/evaluator.h"

namespace flashcov {

// report.json's `schema_version`: raised when a field of report.json changes meaning or goes
// away (a new field does not raise it).
inline constexpr int kReportSchemaVersion = 1;

// report.json: results only, byte-identical for any thread count. `gradient` may be empty.
std::string ReportJson(const Scene& scene, const World& world,
                       const std::vector<SensorSpec>& sensors, const Evaluation& ev,
                       const std::vector<Vec6>& gradient);

// One model's object of `flashcov model` (apps/README.md): R_c, z_min, z_max, z_h and z_v (null
// where infinite), center, and with `depth` (m) depth and the lateral resolutions R_h, R_v there.
void WriteModelIntrinsics(JsonWriter& w, const SensorModel& m, const DerivedRanges& d,
                          std::optional<double> depth);

// sensors.csv (the output sensors_csv): one row per sensor with report.json's per-sensor fields,
// index,model,x,y,z,eta_deg,omega_deg,gamma_deg,covered_area,cell_area,cell_H and with a gradient
// its six components dH_dx ... dH_dgamma; numbers as report.json writes them (shortest
// round-trip), the model name quoted as RFC 4180 wants when it holds a comma or quote.
std::string SensorsCsv(const std::vector<SensorSpec>& sensors, const Evaluation& ev,
                       const std::vector<Vec6>& gradient);
// `text` as one RFC 4180 CSV field.
std::string CsvField(const std::string& text);

// index,cx,cy,cz,nx,ny,nz,area,phi,coverage,best_sensor,k,gamma,psi,reason,surface (file
// coordinates; surface the point's class by name, engine/world/surface.h).
// `sensors` are the evaluated sensors (local frame, PlaceSensors): Γ and Ψ of each point's best
// sensor are recomputed from them. The sink gets the rows in order, formatted on all threads
// about a megabyte at a time while earlier ones are written (a few tens of MB in flight at
// most): the same bytes for any thread count. `progress` is told the fraction written after
// each chunk.
std::string PerPointCsv(const Scene& scene, const World& world,
                        const std::vector<PlacedSensor>& sensors, const Evaluation& ev);
// The per-point CSV's first line, and its rows one at a time (PerPointCsv's bytes): the row of
// task point t, printed with index `printed` (for a part of the world, the point's index in the
// whole: World::part).
inline constexpr const char* kPerPointCsvHeader =
    "index,cx,cy,cz,nx,ny,nz,area,phi,coverage,best_sensor,k,gamma,psi,reason,surface\n";
class PointRows {
 public:
  PointRows(const Scene& scene, const World& world, const std::vector<PlacedSensor>& sensors,
            const Evaluation& ev);
  void Append(std::string& out, std::size_t t, std::size_t printed) const;

 private:
  const Scene& scene_;
  const World& world_;
  const std::vector<PlacedSensor>& sensors_;
  const Evaluation& ev_;
  std::vector<SensorFrameT<double>> frames_;
};
void PerPointCsv(const Scene& scene, const World& world, const std::vector<PlacedSensor>& sensors,
                 const Evaluation& ev, const OutputSet::Sink& sink,
                 const ProgressFn& progress = {});

struct CoveragePlyOptions {
  // output.coverage_ply.vertices: shared. Each distinct vertex once (x, y, z only) and the
  // colours on the faces, about a third of the size; per face (false) each face has its own
  // three coloured vertices.
  bool shared_vertices = false;
};

// coverage.ply (apps/README.md, "coverage.ply"), binary little-endian in file coordinates: per
// face, unshared vertices (double) with colours, coverage, k, best_sensor and surface (the
// Surface code), and the same fields on the faces; shared, the distinct vertices and every field
// on the faces. Colours
// follow a ramp over the covered points' coverage, whose ends a header comment gives. Streamed
// like PerPointCsv: the same bytes for any thread count, bounded memory, `progress` per chunk.
std::string CoveragePly(const World& world, const Evaluation& ev,
                        const CoveragePlyOptions& options = {});
void CoveragePly(const World& world, const Evaluation& ev, const OutputSet::Sink& sink,
                 const CoveragePlyOptions& options = {}, const ProgressFn& progress = {});

// coverage.ply per face (the default layout) from a world held in parts (World::part): its
// header for the whole world, and each point's records, the process that writes putting every
// part's in the whole world's point order (vertices first, then faces) for CoveragePly's bytes.
// `ramp` holds the ends of the colour ramp over the whole world's covered points: the least and
// largest of every part's CoveredRampEnds.
std::array<double, 2> CoveredRampEnds(const Evaluation& ev);  // {+inf, −inf} for none
class PerFacePlyRecords {
 public:
  PerFacePlyRecords(const World& world, const Evaluation& ev, std::array<double, 2> ramp);
  static const std::size_t kVertexBytes;  // a point's three vertices
  static const std::size_t kFaceBytes;    // a point's face
  std::string Head(std::size_t total_points) const;
  // Append point t's records; `index` is its index in the whole world.
  void AppendVertices(std::string& out, std::size_t t) const;
  void AppendFace(std::string& out, std::size_t t, std::size_t index) const;

 private:
  const World& world_;
  const PointResults& points_;
  double lo_, hi_;
};

// The colour of a coverage value on the heatmap's coverage field: `lo`..`hi` mapped through a
// perceptual ramp (dark purple to yellow).
void CoverageColour(double value, double lo, double hi, unsigned char rgb[3]);
// The overview's colour of a covered point (heatmap.png's default field, coverage.ply): the
// same ramp up to kOverviewRampTop (engine/base/palette.h), dark purple to teal.
void OverviewColour(double value, double lo, double hi, unsigned char rgb[3]);

}  // namespace flashcov
