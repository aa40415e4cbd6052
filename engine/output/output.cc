#include "engine/output/output.h"

#include <charconv>
#include <cmath>
#include <cstring>

#include "engine/base/json.h"
#include "engine/base/parallel.h"

namespace flashcov {

std::string ReportJson(const Scene& scene, const World& world,
                       const std::vector<SensorSpec>& sensors, const Evaluation& ev,
                       const std::vector<Vec6>& gradient) {
  JsonWriter w;
  w.BeginObject();
  w.Key("H").Number(ev.H);
  w.Key("H_normalized").Number(ev.H_normalized);
  w.Key("total_area").Number(ev.total_area);
  w.Key("weighted_area").Number(ev.weighted_area);
  w.Key("covered_area").Number(ev.covered_area);
  w.Key("covered_fraction").Number(ev.covered_fraction);
  w.Key("k_histogram").NumberArray(ev.k_histogram.data(), ev.k_histogram.size());
  w.Key("area_by_reason").BeginObject();
  for (int r = 0; r < kReasonCount; ++r)
    w.Key(ReasonName(static_cast<Reason>(r))).Number(ev.area_by_reason[r]);
  w.EndObject();
  w.Key("task_points").Int(static_cast<long long>(world.points.size()));
  w.Key("skipped_triangles").Int(static_cast<long long>(world.skipped_triangles));
  w.Key("rays_cast").Int(static_cast<long long>(ev.rays_cast));
  w.Key("sensors").BeginArray();
  for (std::size_t i = 0; i < sensors.size(); ++i) {
    const SensorSpec& s = sensors[i];
    const SensorSummary& sum = ev.sensors[i];
    w.BeginObject();
    w.Key("index").Int(static_cast<long long>(i));
    w.Key("model").String(s.model);
    w.Key("position").NumberArray(s.pose.position.data(), 3);
    const Vec3 deg = s.pose.euler * (180.0 / kPi);
    w.Key("rotation_deg").NumberArray(deg.data(), 3);
    w.Key("covered_area").Number(sum.covered_area);
    w.Key("cell_area").Number(sum.cell_area);
    w.Key("cell_H").Number(sum.cell_H);
    if (!gradient.empty()) w.Key("gradient").NumberArray(gradient[i].data(), 6);
    w.EndObject();
  }
  w.EndArray();
  (void)scene;
  w.EndObject();
  return w.str();
}

namespace {

// printf("%.<digits>g", x) in the C locale, as std::to_chars defines it (the same bytes; no
// locale, no format parsing: several times faster).
void AppendG(std::string& out, double x, int digits = 10) {
  char buf[40];
  const auto r = std::to_chars(buf, buf + sizeof buf, x, std::chars_format::general, digits);
  out.append(buf, r.ptr);
}

void AppendInt(std::string& out, long long x) {
  char buf[24];
  const auto r = std::to_chars(buf, buf + sizeof buf, x);
  out.append(buf, r.ptr);
}

// One row of the per-point CSV (apps/README.md): index, centroid (file coordinates, 15
// significant digits: a city's millimetres), normal, area, φ, coverage (10 digits), best
// sensor, k, Γ and Ψ of the best (empty for none), reason.
void AppendPointRow(std::string& out, const Scene& scene, const World& world,
                    const std::vector<PlacedSensor>& sensors,
                    const std::vector<SensorFrameT<double>>& frames, const Evaluation& ev,
                    std::size_t t) {
  const TaskPoints& tp = world.points;
  AppendInt(out, static_cast<long long>(t));
  const Vec3 c = world.ToFile(tp.Centroid(t));
  for (int k = 0; k < 3; ++k) {
    out += ',';
    AppendG(out, c[k], 15);
  }
  for (double v : {tp.nx[t], tp.ny[t], tp.nz[t], tp.area[t], tp.Phi(t), ev.points.coverage[t]}) {
    out += ',';
    AppendG(out, v);
  }
  out += ',';
  AppendInt(out, ev.points.Best(t));
  out += ',';
  AppendInt(out, ev.points.k[t]);
  out += ',';
  const std::optional<PointMeasure> m = BestMeasure(scene, world, sensors, frames, ev.points, t);
  if (m) AppendG(out, m->gamma);
  out += ',';
  if (m) {
    if (std::isfinite(m->psi))
      AppendG(out, m->psi);
    else
      out += "inf";
  }
  out += ',';
  out += ReasonName(static_cast<Reason>(ev.points.reason[t]));
  out += '\n';
}

}  // namespace

std::string PerPointCsv(const Scene& scene, const World& world,
                        const std::vector<PlacedSensor>& sensors, const Evaluation& ev) {
  std::string all;
  PerPointCsv(scene, world, sensors, ev, [&](std::string_view chunk) { all += chunk; });
  return all;
}

void PerPointCsv(const Scene& scene, const World& world, const std::vector<PlacedSensor>& sensors,
                 const Evaluation& ev, const OutputSet::Sink& sink) {
  // Rows are formatted in parallel, kRows to a piece, and handed to the sink in order, a
  // batch of kPieces at a time (about 20 MB in flight): the same bytes for any thread count.
  constexpr std::size_t kRows = 8192, kPieces = 32;
  const std::size_t n = world.points.size();
  const std::vector<SensorFrameT<double>> frames = SensorFrames(sensors);
  sink("index,cx,cy,cz,nx,ny,nz,area,phi,coverage,best_sensor,k,gamma,psi,reason\n");
  std::vector<std::string> pieces(kPieces);
  for (std::size_t first = 0; first < n; first += kRows * kPieces) {
    const std::size_t count = std::min(kPieces, BlockCount(n - first, kRows));
    ParallelForBlocks(count, [&](std::size_t b) {
      std::string& out = pieces[b];
      out.clear();
      const std::size_t t0 = first + b * kRows, t1 = std::min(n, t0 + kRows);
      for (std::size_t t = t0; t < t1; ++t)
        AppendPointRow(out, scene, world, sensors, frames, ev, t);
    });
    for (std::size_t b = 0; b < count; ++b) sink(pieces[b]);
  }
}

void CoverageColour(double value, double lo, double hi, unsigned char rgb[3]) {
  // A viridis-like ramp by five anchors (dark blue → teal → green → yellow).
  static const double kAnchors[5][3] = {
      {68, 1, 84}, {59, 82, 139}, {33, 145, 140}, {94, 201, 98}, {253, 231, 37}};
  double s = hi > lo ? (value - lo) / (hi - lo) : 1.0;
  s = std::clamp(s, 0.0, 1.0) * 4.0;
  const int i = std::min(3, static_cast<int>(s));
  const double f = s - i;
  for (int k = 0; k < 3; ++k)
    rgb[k] =
        static_cast<unsigned char>(std::lround(kAnchors[i][k] * (1 - f) + kAnchors[i + 1][k] * f));
}

std::string CoveragePly(const World& world, const Evaluation& ev) {
  std::string all;
  CoveragePly(world, ev, [&](std::string_view chunk) { all += chunk; });
  return all;
}

void CoveragePly(const World& world, const Evaluation& ev, const OutputSet::Sink& sink) {
  const TaskPoints& tp = world.points;
  const std::size_t n = tp.size();
  double lo = kInf, hi = -kInf;
  for (std::size_t t = 0; t < n; ++t)
    if (ev.points.Best(t) >= 0)
      lo = std::min(lo, ev.points.coverage[t]), hi = std::max(hi, ev.points.coverage[t]);
  const std::string head =
      "ply\nformat binary_little_endian 1.0\ncomment flashcov coverage: file coordinates, "
      "one face per task point\nelement vertex " +
      std::to_string(3 * n) +
      "\nproperty double x\nproperty double y\nproperty double z\nproperty uchar red\n"
      "property uchar green\nproperty uchar blue\nproperty float coverage\nproperty ushort k\n"
      "property int best_sensor\nelement face " +
      std::to_string(n) +
      "\nproperty list uchar int vertex_indices\nproperty float coverage\nproperty ushort k\n"
      "property int best_sensor\nend_header\n";
  sink(head);
  constexpr std::size_t kVertexBytes = 3 * 8 + 3 + 4 + 2 + 4;
  constexpr std::size_t kFaceBytes = 1 + 3 * 4 + 4 + 2 + 4;
  constexpr std::size_t kPointsPerChunk = 1 << 15;
  auto put = [](char*& dst, const void* src, std::size_t bytes) {
    std::memcpy(dst, src, bytes);
    dst += bytes;
  };
  std::string buf;
  // Vertices (3 per task point), then faces, chunk by chunk.
  for (int pass = 0; pass < 2; ++pass) {
    for (std::size_t t0 = 0; t0 < n; t0 += kPointsPerChunk) {
      const std::size_t t1 = std::min(n, t0 + kPointsPerChunk);
      buf.resize((t1 - t0) * (pass == 0 ? 3 * kVertexBytes : kFaceBytes));
      char* dst = buf.data();
      for (std::size_t t = t0; t < t1; ++t) {
        const float cov = static_cast<float>(ev.points.coverage[t]);
        const std::uint16_t k = ev.points.k[t];
        const std::int32_t best = ev.points.Best(t);
        if (pass == 1) {
          const unsigned char three = 3;
          put(dst, &three, 1);
          for (int c = 0; c < 3; ++c) {
            const std::int32_t idx = static_cast<std::int32_t>(3 * t + c);
            put(dst, &idx, 4);
          }
          put(dst, &cov, 4);
          put(dst, &k, 2);
          put(dst, &best, 4);
          continue;
        }
        Vec3 corner[3];
        if (!tp.corners.empty()) {
          for (int c = 0; c < 3; ++c)
            corner[c] = Vec3(tp.corners[9 * t + 3 * c], tp.corners[9 * t + 3 * c + 1],
                             tp.corners[9 * t + 3 * c + 2]);
        } else {
          const std::uint32_t tri = world.TriangleOfPoint(t);
          for (int c = 0; c < 3; ++c) corner[c] = world.LocalVertex(world.triangles[3 * tri + c]);
        }
        unsigned char rgb[3] = {150, 150, 150};
        if (ev.points.Best(t) >= 0 && ev.points.k[t] > 0)
          CoverageColour(ev.points.coverage[t], lo, hi, rgb);
        else if (ev.points.Best(t) >= 0)
          rgb[0] = rgb[1] = rgb[2] = 110;  // seen, not covered
        for (int c = 0; c < 3; ++c) {
          const Vec3 p = world.ToFile(corner[c]);
          put(dst, p.data(), 24);
          put(dst, rgb, 3);
          put(dst, &cov, 4);
          put(dst, &k, 2);
          put(dst, &best, 4);
        }
      }
      sink(buf);
    }
  }
}

}  // namespace flashcov
