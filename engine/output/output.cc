#include "engine/output/output.h"

#include <array>
#include <bit>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <functional>
#include <string_view>

#include "engine/base/json.h"
#include "engine/base/parallel.h"
#include "sensors/error.h"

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

// Streamed files go to the sink in chunks of about kChunkBytes, made on all threads while the
// earlier ones are written, with at most kMaxChunksInFlight alive (a few tens of MB whatever
// the file's size). A megabyte is where writing coverage.ply on the Linz benchmark stops
// getting faster (256 KiB … 4 MiB measured).
constexpr std::size_t kChunkBytes = std::size_t{1} << 20;
constexpr std::size_t kMaxChunksInFlight = 32;

// A run of a streamed file's items (rows, vertices, faces), `per_chunk` to a chunk:
// write(begin, end, out) makes `out` the bytes of items [begin, end). `out` is a buffer of an
// earlier chunk, so a writer of fixed-size records only resizes it (no fill, no allocation).
struct Section {
  std::size_t items = 0;
  std::size_t per_chunk = 1;
  std::function<void(std::size_t begin, std::size_t end, std::string& out)> write;
};

// `head`, then the sections' items in order, chunk by chunk through OrderedChunks
// (engine/base/parallel.h): the same bytes for any thread count. `progress` is told the
// fraction of chunks written after each one.
void StreamSections(std::string_view head, const std::vector<Section>& sections,
                    const OutputSet::Sink& sink, const ProgressFn& progress) {
  sink(head);
  std::vector<std::size_t> first_chunk{0};
  for (const Section& s : sections)
    first_chunk.push_back(first_chunk.back() + BlockCount(s.items, s.per_chunk));
  const std::size_t chunks = first_chunk.back();
  const auto make = [&](std::size_t c, std::string& out) {
    std::size_t s = 0;
    while (c >= first_chunk[s + 1]) ++s;
    const Section& section = sections[s];
    const std::size_t begin = (c - first_chunk[s]) * section.per_chunk;
    section.write(begin, std::min(section.items, begin + section.per_chunk), out);
  };
  const auto take = [&](std::size_t c, const std::string& out) {
    sink(out);
    Report(progress, static_cast<double>(c + 1) / static_cast<double>(chunks));
  };
  OrderedChunks<std::string>(chunks, std::min(kMaxChunksInFlight, 2 * WorkerCount()), make, take);
  if (chunks == 0) Report(progress, 1.0);
}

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

// Rows per chunk of the per-point CSV: a row is 70 to 130 bytes.
constexpr std::size_t kCsvRowsPerChunk = kChunkBytes / 80;

}  // namespace

std::string PerPointCsv(const Scene& scene, const World& world,
                        const std::vector<PlacedSensor>& sensors, const Evaluation& ev) {
  std::string all;
  PerPointCsv(scene, world, sensors, ev, [&](std::string_view chunk) { all += chunk; });
  return all;
}

void PerPointCsv(const Scene& scene, const World& world, const std::vector<PlacedSensor>& sensors,
                 const Evaluation& ev, const OutputSet::Sink& sink, const ProgressFn& progress) {
  const std::vector<SensorFrameT<double>> frames = SensorFrames(sensors);
  Section rows;
  rows.items = world.points.size();
  rows.per_chunk = kCsvRowsPerChunk;
  rows.write = [&](std::size_t t0, std::size_t t1, std::string& out) {
    out.clear();
    for (std::size_t t = t0; t < t1; ++t) AppendPointRow(out, scene, world, sensors, frames, ev, t);
  };
  StreamSections("index,cx,cy,cz,nx,ny,nz,area,phi,coverage,best_sensor,k,gamma,psi,reason\n",
                 {rows}, sink, progress);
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

namespace {

// ---- coverage.ply: colours (apps/README.md, "coverage.ply") ----

// The colour ramp's ends: the smallest and largest coverage of the covered points; lo > hi
// when none is covered.
struct Ramp {
  double lo = kInf, hi = -kInf;
  bool Empty() const { return !(lo <= hi); }
};

bool Covered(const PointResults& p, std::size_t t) {
  return p.k[t] > 0 && p.Best(t) >= 0;
}

Ramp CoveredRamp(const PointResults& p, std::size_t n) {
  constexpr std::size_t kBlock = std::size_t{1} << 16;
  std::vector<Ramp> block(BlockCount(n, kBlock));
  ParallelForBlocks(block.size(), [&](std::size_t b) {
    Ramp r;
    for (std::size_t t = b * kBlock, t1 = std::min(n, t + kBlock); t < t1; ++t)
      if (Covered(p, t)) r.lo = std::min(r.lo, p.coverage[t]), r.hi = std::max(r.hi, p.coverage[t]);
    block[b] = r;
  });
  Ramp all;  // min and max: the same in any order
  for (const Ramp& r : block) all.lo = std::min(all.lo, r.lo), all.hi = std::max(all.hi, r.hi);
  return all;
}

// The colour of task point t, the one place coverage.ply's colours are chosen: a covered point
// on the ramp, a point a sensor sees but none covers grey 110, a point no sensor sees grey 150.
using Rgb = std::array<unsigned char, 3>;
Rgb PointColour(const PointResults& p, std::size_t t, const Ramp& ramp) {
  constexpr unsigned char kSeenGrey = 110, kUnseenGrey = 150;
  Rgb rgb;
  if (Covered(p, t)) {
    CoverageColour(p.coverage[t], ramp.lo, ramp.hi, rgb.data());
    return rgb;
  }
  rgb.fill(p.Best(t) >= 0 ? kSeenGrey : kUnseenGrey);
  return rgb;
}

// The header comment giving the ramp's ends, as the shortest decimals that read back as the
// same doubles.
std::string RampComment(const Ramp& ramp) {
  if (ramp.Empty()) return "comment flashcov ramp: none (no covered points)\n";
  char lo[32], hi[32];
  const auto l = std::to_chars(lo, lo + sizeof lo, ramp.lo);
  const auto h = std::to_chars(hi, hi + sizeof hi, ramp.hi);
  return "comment flashcov ramp: coverage " + std::string(lo, l.ptr) + " .. " +
         std::string(hi, h.ptr) + " (covered points)\n";
}

// ---- coverage.ply: records ----

// coverage.ply's records (little-endian, no padding) are written field by field, each from a
// register: a record assembled in memory and copied whole stalls on store forwarding, about
// three times slower on the Linz benchmark.
static_assert(std::endian::native == std::endian::little);
constexpr std::size_t kPositionBytes = 3 * 8;     // x, y, z (double)
constexpr std::size_t kRgbBytes = 3;              // red, green, blue (uchar)
constexpr std::size_t kFieldBytes = 4 + 2 + 4;    // coverage (float), k (ushort), best_sensor (int)
constexpr std::size_t kIndicesBytes = 1 + 3 * 4;  // vertex_indices (list uchar int, always 3)
// Three vertices of position, colour and fields per face, and a face of indices and fields.
constexpr std::size_t kFaceVertexBytes = kPositionBytes + kRgbBytes + kFieldBytes;
constexpr std::size_t kPerFaceFaceBytes = kIndicesBytes + kFieldBytes;

template <class T>
char* Put(char* dst, T value) {
  std::memcpy(dst, &value, sizeof value);
  return dst + sizeof value;
}

char* PutPosition(char* dst, const Vec3& file) {
  dst = Put(dst, file.x());
  dst = Put(dst, file.y());
  return Put(dst, file.z());
}

char* PutRgb(char* dst, const Rgb& rgb) {
  for (const unsigned char c : rgb) dst = Put(dst, c);
  return dst;
}

char* PutFields(char* dst, const PointResults& p, std::size_t t) {
  dst = Put(dst, static_cast<float>(p.coverage[t]));
  dst = Put(dst, p.k[t]);
  return Put(dst, static_cast<std::int32_t>(p.Best(t)));
}

char* PutIndices(char* dst, std::uint32_t a, std::uint32_t b, std::uint32_t c) {
  dst = Put(dst, std::uint8_t{3});
  for (const std::uint32_t v : {a, b, c}) dst = Put(dst, static_cast<std::int32_t>(v));
  return dst;
}

// The corners of task point t, local coordinates.
std::array<Vec3, 3> LocalCorners(const World& w, std::size_t t) {
  const TaskPoints& tp = w.points;
  std::array<Vec3, 3> v;
  if (tp.corners.empty()) {
    const std::uint32_t* tri = w.triangles.data() + 3 * w.TriangleOfPoint(t);
    for (int j = 0; j < 3; ++j) v[j] = w.LocalVertex(tri[j]);
  } else {
    const double* c = tp.corners.data() + 9 * t;
    for (int j = 0; j < 3; ++j) v[j] = Vec3(c[3 * j], c[3 * j + 1], c[3 * j + 2]);
  }
  return v;
}

// Items [begin, end) into `out`, `bytes` each, by put_one(dst, item) (returning the end).
template <class PutOne>
void PutRecords(std::size_t begin, std::size_t end, std::size_t bytes, std::string& out,
                const PutOne& put_one) {
  out.resize((end - begin) * bytes);
  char* dst = out.data();
  for (std::size_t i = begin; i < end; ++i) dst = put_one(dst, i);
  FLASHCOV_CHECK_EQ(static_cast<std::size_t>(dst - out.data()), out.size());
}

std::string PlyHead(const std::string& comment, const Ramp& ramp, std::size_t vertices,
                    const std::string& vertex_properties, std::size_t faces,
                    const std::string& face_properties) {
  return "ply\nformat binary_little_endian 1.0\ncomment flashcov coverage: " + comment + "\n" +
         RampComment(ramp) + "element vertex " + std::to_string(vertices) + "\n" +
         vertex_properties + "element face " + std::to_string(faces) + "\n" + face_properties +
         "end_header\n";
}

const char* const kXyz = "property double x\nproperty double y\nproperty double z\n";
const char* const kRgb = "property uchar red\nproperty uchar green\nproperty uchar blue\n";
const char* const kFields =
    "property float coverage\nproperty ushort k\nproperty int best_sensor\n";
const char* const kIndices = "property list uchar int vertex_indices\n";

// ---- coverage.ply ----

void PerFacePly(const World& w, const PointResults& p, const Ramp& ramp,
                const OutputSet::Sink& sink, const ProgressFn& progress) {
  const std::size_t n = w.points.size();
  Section vertices{n, kChunkBytes / (3 * kFaceVertexBytes), [&](auto t0, auto t1, auto& out) {
                     PutRecords(t0, t1, 3 * kFaceVertexBytes, out, [&](char* dst, std::size_t t) {
                       const std::array<Vec3, 3> corner = LocalCorners(w, t);
                       const Rgb rgb = PointColour(p, t, ramp);
                       for (const Vec3& c : corner)
                         dst = PutFields(PutRgb(PutPosition(dst, w.ToFile(c)), rgb), p, t);
                       return dst;
                     });
                   }};
  Section faces{n, kChunkBytes / kPerFaceFaceBytes, [&](auto t0, auto t1, auto& out) {
                  PutRecords(t0, t1, kPerFaceFaceBytes, out, [&](char* dst, std::size_t t) {
                    const auto v = static_cast<std::uint32_t>(3 * t);
                    return PutFields(PutIndices(dst, v, v + 1, v + 2), p, t);
                  });
                }};
  const std::string head =
      PlyHead("file coordinates, one face per task point", ramp, 3 * n,
              std::string(kXyz) + kRgb + kFields, n, std::string(kIndices) + kFields);
  StreamSections(head, {vertices, faces}, sink, progress);
}

}  // namespace

std::string CoveragePly(const World& world, const Evaluation& ev) {
  std::string all;
  CoveragePly(world, ev, [&](std::string_view chunk) { all += chunk; });
  return all;
}

void CoveragePly(const World& world, const Evaluation& ev, const OutputSet::Sink& sink,
                 const ProgressFn& progress) {
  PerFacePly(world, ev.points, CoveredRamp(ev.points, world.points.size()), sink, progress);
}

}  // namespace flashcov
