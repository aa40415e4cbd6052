#include "engine/output/output.h"

#include <algorithm>
#include <array>
#include <bit>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <functional>
#include <string_view>

#include "engine/base/buffer.h"
#include "engine/base/json.h"
#include "engine/base/palette.h"
#include "engine/base/parallel.h"
#include "engine/world/surface.h"
#include "sensors/error.h"

namespace flashcov {

namespace {

void WriteBySurface(JsonWriter& w, const char* key, const std::array<double, kSurfaceCount>& a) {
  w.Key(key).BeginObject();
  for (const Surface s : kSurfaceReportOrder) w.Key(SurfaceName(s)).Number(a[static_cast<int>(s)]);
  w.EndObject();
}

}  // namespace

std::string ReportJson(const Scene& scene, const World& world,
                       const std::vector<SensorSpec>& sensors, const Evaluation& ev,
                       const std::vector<Vec6>& gradient) {
  JsonWriter w;
  w.BeginObject();
  w.Key("schema_version").Int(kReportSchemaVersion);
  w.Key("H").Number(ev.H);
  w.Key("H_normalized").Number(ev.H_normalized);
  w.Key("total_area").Number(ev.total_area);
  w.Key("weighted_area").Number(ev.weighted_area);
  w.Key("covered_area").Number(ev.covered_area);
  w.Key("covered_fraction").Number(ev.covered_fraction);
  w.Key("covered_weighted_fraction").Number(ev.covered_weighted_fraction);
  w.Key("k_histogram").NumberArray(ev.k_histogram.data(), ev.k_histogram.size());
  w.Key("area_by_reason").BeginObject();
  for (int r = 0; r < kReasonCount; ++r)
    w.Key(ReasonName(static_cast<Reason>(r))).Number(ev.area_by_reason[r]);
  w.EndObject();

  WriteBySurface(w, "area_by_surface", ev.area_by_surface);
  WriteBySurface(w, "covered_area_by_surface", ev.covered_area_by_surface);
  w.Key("task_points")
      .Int(static_cast<long long>(world.part ? world.part->total_points : world.points.size()));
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

void WriteModelIntrinsics(JsonWriter& w, const SensorModel& m, const DerivedRanges& d,
                          std::optional<double> depth) {
  w.BeginObject();
  w.Key("R_c").Number(d.R_c);
  w.Key("z_min").Number(d.z_min);
  w.Key("z_max").Number(d.z_max);
  w.Key("z_h").NumberOrNull(d.z_h);
  w.Key("z_v").NumberOrNull(d.z_v);
  w.Key("center").NumberArray(d.center.data(), 3);
  if (depth) {
    w.Key("depth").Number(*depth);
    w.Key("R_h").Number(LateralResolutionH(m.receiver_fov_azimuth, m.width_px, *depth));
    w.Key("R_v").Number(LateralResolutionV(m.receiver_fov_elevation, m.height_px, *depth));
  }
  w.EndObject();
}

std::string SensorsCsv(const std::vector<SensorSpec>& sensors, const Evaluation& ev,
                       const std::vector<Vec6>& gradient) {
  std::string out = "index,model,x,y,z,eta_deg,omega_deg,gamma_deg,covered_area,cell_area,cell_H";
  if (!gradient.empty()) out += ",dH_dx,dH_dy,dH_dz,dH_deta,dH_domega,dH_dgamma";
  out += "\n";
  for (std::size_t i = 0; i < sensors.size(); ++i) {
    const SensorSpec& s = sensors[i];
    const SensorSummary& sum = ev.sensors[i];
    out += std::to_string(i) + "," + CsvField(s.model);
    const Vec3 deg = s.pose.euler * (180.0 / kPi);
    for (double x : {s.pose.position.x(), s.pose.position.y(), s.pose.position.z(), deg.x(),
                     deg.y(), deg.z(), sum.covered_area, sum.cell_area, sum.cell_H})
      out += "," + FormatNumber(x);
    if (!gradient.empty())
      for (int k = 0; k < 6; ++k) out += "," + FormatNumber(gradient[i][k]);
    out += "\n";
  }
  return out;
}

std::string CsvField(const std::string& text) {
  if (text.find_first_of(",\"\r\n") == std::string::npos) return text;
  std::string q = "\"";
  for (const char c : text) q += c == '"' ? std::string("\"\"") : std::string(1, c);
  return q + "\"";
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
  // The values most rows hold (φ = 1 without relevance boxes, no coverage, the normals of
  // ground and walls) as printf writes them at any precision, without the general conversion.
  if (x == 0.0 || x == 1.0 || x == -1.0) {
    if (std::signbit(x)) out += '-';
    out += x == 0.0 ? '0' : '1';
    return;
  }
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
// sensor, k, Γ and Ψ of the best (empty for none), reason, surface class.
void AppendPointRow(std::string& out, const Scene& scene, const World& world,
                    const std::vector<PlacedSensor>& sensors,
                    const std::vector<SensorFrameT<double>>& frames, const Evaluation& ev,
                    std::size_t t, std::size_t printed) {
  const TaskPoints& tp = world.points;
  AppendInt(out, static_cast<long long>(printed));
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
  out += ',';
  out += SurfaceName(world.SurfaceOfPoint(t));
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
    for (std::size_t t = t0; t < t1; ++t)
      AppendPointRow(out, scene, world, sensors, frames, ev, t, t);
  };
  StreamSections(kPerPointCsvHeader, {rows}, sink, progress);
}

PointRows::PointRows(const Scene& scene, const World& world,
                     const std::vector<PlacedSensor>& sensors, const Evaluation& ev)
    : scene_(scene), world_(world), sensors_(sensors), ev_(ev), frames_(SensorFrames(sensors)) {}

void PointRows::Append(std::string& out, std::size_t t, std::size_t printed) const {
  AppendPointRow(out, scene_, world_, sensors_, frames_, ev_, t, printed);
}

void OverviewColour(double value, double lo, double hi, unsigned char rgb[3]) {
  const double s = hi > lo ? std::clamp((value - lo) / (hi - lo), 0.0, 1.0) : 1.0;
  CoverageColour(kOverviewRampTop * s, 0.0, 1.0, rgb);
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

// The colour of task point t, the one place coverage.ply's colours are chosen, as the
// overview map chooses them (apps/README.md, "heatmap.png"): a covered point on the overview's
// ramp, any other in the muted tone of its reason; without a reason (an evaluation without
// them) grey 110 where a sensor sees it, grey 150 where none does.
using Rgb = std::array<unsigned char, 3>;
Rgb PointColour(const PointResults& p, std::size_t t, const Ramp& ramp) {
  constexpr unsigned char kSeenGrey = 110, kUnseenGrey = 150;
  Rgb rgb;
  if (Covered(p, t)) {
    OverviewColour(p.coverage[t], ramp.lo, ramp.hi, rgb.data());
    return rgb;
  }
  if (t < p.reason.size() && p.reason[t] > 0 && p.reason[t] < kReasonCount)
    return kMutedReasonPalette[p.reason[t]];
  rgb.fill(p.Best(t) >= 0 ? kSeenGrey : kUnseenGrey);
  return rgb;
}

// The header comment naming the uncovered tones.
std::string TonesComment() {
  std::string s = "comment flashcov uncovered by reason (red green blue):";
  for (int r = 1; r < kReasonCount; ++r) {
    const Rgb& c = kMutedReasonPalette[r];
    s += std::string(" ") + ReasonName(static_cast<Reason>(r)) + " " + std::to_string(c[0]) + " " +
         std::to_string(c[1]) + " " + std::to_string(c[2]) + (r + 1 < kReasonCount ? "," : "");
  }
  return s + "\n";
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

// The header comment giving the surface codes.
std::string SurfaceComment() {
  std::string s = "comment flashcov surface codes:";
  for (int c = 0; c < kSurfaceCount; ++c)
    s += std::string(c ? ", " : " ") + std::to_string(c) + " " + kSurfaceNames[c];
  return s + "\n";
}

// ---- coverage.ply: records ----

// coverage.ply's records (little-endian, no padding) are written field by field, each from a
// register: a record assembled in memory and copied whole stalls on store forwarding, about
// three times slower on the Linz benchmark.
static_assert(std::endian::native == std::endian::little);
constexpr std::size_t kPositionBytes = 3 * 8;  // x, y, z (double)
constexpr std::size_t kRgbBytes = 3;           // red, green, blue (uchar)
// coverage (float), k (ushort), best_sensor (int), surface (uchar)
constexpr std::size_t kFieldBytes = 4 + 2 + 4 + 1;
constexpr std::size_t kIndicesBytes = 1 + 3 * 4;  // vertex_indices (list uchar int, always 3)
// Per face: three vertices of position, colour and fields, and a face of indices and fields.
constexpr std::size_t kFaceVertexBytes = kPositionBytes + kRgbBytes + kFieldBytes;
constexpr std::size_t kPerFaceFaceBytes = kIndicesBytes + kFieldBytes;
// Shared: a vertex is its position; a face has indices, colour and fields.
constexpr std::size_t kSharedFaceBytes = kIndicesBytes + kRgbBytes + kFieldBytes;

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

char* PutFields(char* dst, const PointResults& p, std::size_t t, Surface surface) {
  dst = Put(dst, static_cast<float>(p.coverage[t]));
  dst = Put(dst, p.k[t]);
  dst = Put(dst, static_cast<std::int32_t>(p.Best(t)));
  return Put(dst, static_cast<std::uint8_t>(surface));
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
         RampComment(ramp) + TonesComment() + SurfaceComment() + "element vertex " +
         std::to_string(vertices) + "\n" + vertex_properties + "element face " +
         std::to_string(faces) + "\n" + face_properties + "end_header\n";
}

const char* const kXyz = "property double x\nproperty double y\nproperty double z\n";
const char* const kRgb = "property uchar red\nproperty uchar green\nproperty uchar blue\n";
const char* const kFields =
    "property float coverage\nproperty ushort k\nproperty int best_sensor\n"
    "property uchar surface\n";
const char* const kIndices = "property list uchar int vertex_indices\n";

// ---- coverage.ply: corners shared by exact coordinates (shared vertices with max_edge) ----

// The task points' corners (corner c = 3 t + j is corner j of point t) shared by exact file
// coordinates: vertex[c] is corner c's vertex, numbered in first-use (corner) order, with
// kFirstUse set on the corner that introduces it; the corners of chunk k (kCornersPerChunk
// each) introduce vertices first_vertex[k] … first_vertex[k + 1] − 1.
constexpr std::uint32_t kFirstUse = 0x80000000u;
constexpr std::size_t kCornersPerChunk = std::size_t{1} << 15;
struct SharedCorners {
  Buffer<std::uint32_t> vertex;
  std::vector<std::uint32_t> first_vertex;
};

// Corner c with max_edge, file coordinates.
Vec3 FileCorner(const World& w, std::size_t c) {
  const double* p = w.points.corners.data() + 3 * c;
  return w.ToFile(Vec3(p[0], p[1], p[2]));
}

// splitmix64's finaliser.
std::uint64_t Mix(std::uint64_t h) {
  h = (h ^ (h >> 30)) * 0xbf58476d1ce4e5b9ull;
  h = (h ^ (h >> 27)) * 0x94d049bb133111ebull;
  return h ^ (h >> 31);
}

// Equal coordinates hash equally (−0 as 0, which == takes for equal).
std::uint64_t CornerHash(const Vec3& p) {
  std::uint64_t h = 0;
  for (int d = 0; d < 3; ++d) h = Mix(h ^ std::bit_cast<std::uint64_t>(p[d] == 0 ? 0.0 : p[d]));
  return h;
}

// Corners by their coordinates' hash: an open-addressing table, at most half full, whose Reset
// is O(1) (a new generation), reused by one task for many small sets.
class CornerTable {
 public:
  void Reset(std::size_t count) {
    std::size_t size = 64;
    while (size < 2 * count) size *= 2;
    if (size > slots_.size()) slots_.assign(size, Slot{}), generation_ = 0;
    mask_ = size - 1;
    ++generation_;
  }
  // The corner first added with this hash for which same(corner) holds (equal coordinates);
  // `corner`, added, when there is none.
  template <class Same>
  std::uint32_t First(std::uint64_t hash, std::uint32_t corner, const Same& same) {
    for (std::size_t s = hash & mask_;; s = (s + 1) & mask_) {
      Slot& slot = slots_[s];
      if (slot.generation != generation_) {
        slot = {hash, corner, generation_};
        return corner;
      }
      if (slot.hash == hash && same(slot.corner)) return slot.corner;
    }
  }

 private:
  struct Slot {
    std::uint64_t hash = 0;
    std::uint32_t corner = 0, generation = 0;
  };
  std::vector<Slot> slots_;
  std::size_t mask_ = 0;
  std::uint32_t generation_ = 0;
};

// Step 1, chunk by chunk (kLocalCorners each: a patch of the mesh, which shares most of its
// vertices within itself): first[c] = the lowest corner of c's chunk at c's coordinates.
constexpr std::size_t kLocalCorners = std::size_t{1} << 14;
void LocalFirsts(const World& w, Buffer<std::uint32_t>& first) {
  const std::size_t n = first.size(), chunks = BlockCount(n, kLocalCorners);
  constexpr std::size_t kChunksPerTask = 16;  // one table each
  ParallelForBlocks(BlockCount(chunks, kChunksPerTask), [&](std::size_t g) {
    CornerTable table;
    for (std::size_t k = g * kChunksPerTask; k < std::min(chunks, (g + 1) * kChunksPerTask); ++k) {
      table.Reset(kLocalCorners);
      for (std::size_t c = k * kLocalCorners, c1 = std::min(n, c + kLocalCorners); c < c1; ++c) {
        const Vec3 p = FileCorner(w, c);
        first[c] = table.First(CornerHash(p), static_cast<std::uint32_t>(c),
                               [&](std::uint32_t other) { return FileCorner(w, other) == p; });
      }
    }
  });
}

// Step 2, over the candidates, the corners that are their chunk's first at their coordinates
// (only they can be the lowest of all), in corner order: each is hashed; they are scattered
// by the top `bits` bits of the hash into buckets (increasing within one), hash and corner
// together; each bucket goes through a table, coordinates compared only where hashes agree;
// the answers are gathered back in corner order: first[c] = the lowest corner of all at c's
// coordinates. Every pass reads and writes its arrays in order but those comparisons.
void GlobalFirsts(const World& w, Buffer<std::uint32_t>& first) {
  const std::size_t n = first.size();
  constexpr std::size_t kMaxScanChunks = 256;  // the per-chunk bucket counters stay small
  const std::size_t chunk = std::max(kCornersPerChunk, BlockCount(n, kMaxScanChunks));
  const std::size_t chunks = BlockCount(n, chunk);
  // Calls f(c, i) for chunk k's candidates c, i their index in corner order.
  std::vector<std::size_t> candidate_begin(chunks + 1, 0);
  const auto each_candidate = [&](std::size_t k, const auto& f) {
    std::size_t i = candidate_begin[k];
    for (std::size_t c = k * chunk, c1 = std::min(n, c + chunk); c < c1; ++c)
      if (first[c] == c) f(c, i++);
  };
  ParallelForBlocks(chunks, [&](std::size_t k) {
    each_candidate(k, [&](std::size_t, std::size_t) { ++candidate_begin[k + 1]; });
  });
  for (std::size_t k = 0; k < chunks; ++k) candidate_begin[k + 1] += candidate_begin[k];
  const std::size_t m = candidate_begin[chunks];
  Buffer<std::uint64_t> hash(m);
  ParallelForBlocks(chunks, [&](std::size_t k) {
    each_candidate(k,
                   [&](std::size_t c, std::size_t i) { hash[i] = CornerHash(FileCorner(w, c)); });
  });
  int bits = 0;  // buckets of about 16 k candidates, at most 1024 buckets
  while (bits < 10 && (m >> bits) > (std::size_t{1} << 14)) ++bits;
  const std::size_t buckets = std::size_t{1} << bits;
  const auto bucket = [&](std::size_t i) {
    return bits == 0 ? std::size_t{0} : static_cast<std::size_t>(hash[i] >> (64 - bits));
  };
  // Each chunk's count per bucket, then where its candidates go in each bucket.
  std::vector<std::uint32_t> at(chunks * buckets, 0);
  ParallelForBlocks(chunks, [&](std::size_t k) {
    each_candidate(k, [&](std::size_t, std::size_t i) { ++at[k * buckets + bucket(i)]; });
  });
  const std::vector<std::uint32_t> begin = BucketOffsets(at, chunks, buckets);
  Buffer<std::uint64_t> sorted_hash(m);
  Buffer<std::uint32_t> sorted_corner(m);
  const auto each_in_bucket_order = [&](const auto& f) {
    ParallelForBlocks(chunks, [&](std::size_t k) {
      std::vector<std::uint32_t> cursor(at.begin() + k * buckets, at.begin() + (k + 1) * buckets);
      each_candidate(k, [&](std::size_t c, std::size_t i) { f(c, i, cursor[bucket(i)]++); });
    });
  };
  each_in_bucket_order([&](std::size_t c, std::size_t i, std::size_t j) {
    sorted_hash[j] = hash[i];
    sorted_corner[j] = static_cast<std::uint32_t>(c);
  });
  constexpr std::size_t kBucketsPerTask = 16;  // one table each
  ParallelForBlocks(BlockCount(buckets, kBucketsPerTask), [&](std::size_t g) {
    CornerTable table;
    for (std::size_t b = g * kBucketsPerTask; b < std::min(buckets, (g + 1) * kBucketsPerTask);
         ++b) {
      table.Reset(begin[b + 1] - begin[b]);
      for (std::size_t j = begin[b]; j < begin[b + 1]; ++j) {
        const std::uint32_t c = sorted_corner[j];
        sorted_corner[j] = table.First(sorted_hash[j], c, [&](std::uint32_t other) {
          return FileCorner(w, other) == FileCorner(w, c);
        });
      }
    }
  });
  each_in_bucket_order(
      [&](std::size_t c, std::size_t, std::size_t j) { first[c] = sorted_corner[j]; });
}

// Step 3: a corner that was not its chunk's first takes its chunk's first's lowest corner.
// (A candidate whose lowest lies before its chunk got it in step 2 and is left alone; a
// chunk's first is only read here.)
void ResolveFirsts(Buffer<std::uint32_t>& first) {
  const std::size_t n = first.size();
  ParallelForBlocks(BlockCount(n, kLocalCorners), [&](std::size_t k) {
    const std::size_t c0 = k * kLocalCorners;
    for (std::size_t c = c0, c1 = std::min(n, c0 + kLocalCorners); c < c1; ++c)
      if (first[c] != c && first[c] >= c0) first[c] = first[first[c]];
  });
}

// Vertex numbers from the first corners, in place: chunk by chunk the corners that are their
// own first get the next numbers (and kFirstUse), then every other corner its first's number.
SharedCorners NumberVertices(Buffer<std::uint32_t> first) {
  const std::size_t n = first.size(), chunks = BlockCount(n, kCornersPerChunk);
  SharedCorners sc;
  sc.first_vertex.assign(chunks + 1, 0);
  const auto each_corner = [&](std::size_t k, const auto& f) {
    for (std::size_t c = k * kCornersPerChunk, c1 = std::min(n, c + kCornersPerChunk); c < c1; ++c)
      f(c);
  };
  ParallelForBlocks(chunks, [&](std::size_t k) {
    std::uint32_t count = 0;
    each_corner(k, [&](std::size_t c) { count += first[c] == c; });
    sc.first_vertex[k + 1] = count;
  });
  for (std::size_t k = 0; k < chunks; ++k) sc.first_vertex[k + 1] += sc.first_vertex[k];
  ParallelForBlocks(chunks, [&](std::size_t k) {
    std::uint32_t next = sc.first_vertex[k];
    each_corner(k, [&](std::size_t c) {
      if (first[c] == c) first[c] = next++ | kFirstUse;
    });
  });
  // A first corner is only read here, never written: the chunks may run in any order.
  ParallelForBlocks(chunks, [&](std::size_t k) {
    each_corner(k, [&](std::size_t c) {
      if (!(first[c] & kFirstUse)) first[c] = first[first[c]] & ~kFirstUse;
    });
  });
  sc.vertex = std::move(first);
  return sc;
}

SharedCorners ShareCorners(const World& w) {
  const std::size_t n = 3 * w.points.size();
  FLASHCOV_CHECK_LT(n, std::size_t{kFirstUse});  // 3 · 4·10⁸ corners at most
  Buffer<std::uint32_t> first(n);                // written whole by step 1
  LocalFirsts(w, first);
  GlobalFirsts(w, first);
  ResolveFirsts(first);
  return NumberVertices(std::move(first));
}

// ---- coverage.ply: the two layouts ----

// Per face: point t's three vertices, and its face (its vertices 3 index … 3 index + 2).
char* PutFaceVertices(char* dst, const World& w, const PointResults& p, std::size_t t,
                      const Ramp& ramp) {
  const std::array<Vec3, 3> corner = LocalCorners(w, t);
  const Rgb rgb = PointColour(p, t, ramp);
  const Surface surface = w.SurfaceOfPoint(t);
  for (const Vec3& c : corner)
    dst = PutFields(PutRgb(PutPosition(dst, w.ToFile(c)), rgb), p, t, surface);
  return dst;
}
char* PutPerFaceFace(char* dst, const World& w, const PointResults& p, std::size_t t,
                     std::size_t index) {
  const auto v = static_cast<std::uint32_t>(3 * index);
  return PutFields(PutIndices(dst, v, v + 1, v + 2), p, t, w.SurfaceOfPoint(t));
}
std::string PerFaceHead(const Ramp& ramp, std::size_t n) {
  return PlyHead("file coordinates, one face per task point", ramp, 3 * n,
                 std::string(kXyz) + kRgb + kFields, n, std::string(kIndices) + kFields);
}

void PerFacePly(const World& w, const PointResults& p, const Ramp& ramp,
                const OutputSet::Sink& sink, const ProgressFn& progress) {
  const std::size_t n = w.points.size();
  Section vertices{n, kChunkBytes / (3 * kFaceVertexBytes), [&](auto t0, auto t1, auto& out) {
                     PutRecords(t0, t1, 3 * kFaceVertexBytes, out, [&](char* dst, std::size_t t) {
                       return PutFaceVertices(dst, w, p, t, ramp);
                     });
                   }};
  Section faces{n, kChunkBytes / kPerFaceFaceBytes, [&](auto t0, auto t1, auto& out) {
                  PutRecords(t0, t1, kPerFaceFaceBytes, out, [&](char* dst, std::size_t t) {
                    return PutPerFaceFace(dst, w, p, t, t);
                  });
                }};
  StreamSections(PerFaceHead(ramp, n), {vertices, faces}, sink, progress);
}

// Shared vertices: the kept mesh vertices (already compacted in first-use order, and point t
// on triangle t) without max_edge; the corners shared by exact coordinates with it.
void SharedVertexPly(const World& w, const PointResults& p, const Ramp& ramp,
                     const OutputSet::Sink& sink, const ProgressFn& progress) {
  const std::size_t n = w.points.size();
  const bool split = !w.points.corners.empty();
  SharedCorners sc;
  if (split) sc = ShareCorners(w);
  Section vertices;
  if (split) {
    vertices.items = sc.first_vertex.size() - 1;  // corner chunks
    vertices.write = [&](std::size_t k, std::size_t, std::string& out) {
      out.resize((sc.first_vertex[k + 1] - sc.first_vertex[k]) * kPositionBytes);
      char* dst = out.data();
      for (std::size_t c = k * kCornersPerChunk, c1 = std::min(3 * n, c + kCornersPerChunk); c < c1;
           ++c)
        if (sc.vertex[c] & kFirstUse) dst = PutPosition(dst, FileCorner(w, c));
      FLASHCOV_CHECK_EQ(static_cast<std::size_t>(dst - out.data()), out.size());
    };
  } else {
    vertices.items = w.vertices.size() / 3;
    vertices.per_chunk = kChunkBytes / kPositionBytes;
    vertices.write = [&](std::size_t v0, std::size_t v1, std::string& out) {
      PutRecords(v0, v1, kPositionBytes, out, [&](char* dst, std::size_t v) {
        return PutPosition(dst, w.ToFile(w.LocalVertex(static_cast<std::uint32_t>(v))));
      });
    };
  }
  const auto vertex_of = [&](std::size_t t, int j) {
    return split ? sc.vertex[3 * t + j] & ~kFirstUse : w.triangles[3 * w.TriangleOfPoint(t) + j];
  };
  Section faces{n, kChunkBytes / kSharedFaceBytes, [&](auto t0, auto t1, auto& out) {
                  PutRecords(t0, t1, kSharedFaceBytes, out, [&](char* dst, std::size_t t) {
                    dst = PutIndices(dst, vertex_of(t, 0), vertex_of(t, 1), vertex_of(t, 2));
                    return PutFields(PutRgb(dst, PointColour(p, t, ramp)), p, t,
                                     w.SurfaceOfPoint(t));
                  });
                }};
  const std::size_t vertex_count = split ? sc.first_vertex.back() : w.vertices.size() / 3;
  const std::string head =
      PlyHead("file coordinates, one face per task point, shared vertices", ramp, vertex_count,
              kXyz, n, std::string(kIndices) + kRgb + kFields);
  StreamSections(head, {vertices, faces}, sink, progress);
}

}  // namespace

std::string CoveragePly(const World& world, const Evaluation& ev,
                        const CoveragePlyOptions& options) {
  std::string all;
  CoveragePly(
      world, ev, [&](std::string_view chunk) { all += chunk; }, options);
  return all;
}

std::array<double, 2> CoveredRampEnds(const Evaluation& ev) {
  const Ramp r = CoveredRamp(ev.points, ev.points.coverage.size());
  return {r.lo, r.hi};
}

const std::size_t PerFacePlyRecords::kVertexBytes = 3 * kFaceVertexBytes;
const std::size_t PerFacePlyRecords::kFaceBytes = kPerFaceFaceBytes;

PerFacePlyRecords::PerFacePlyRecords(const World& world, const Evaluation& ev,
                                     std::array<double, 2> ramp)
    : world_(world), points_(ev.points), lo_(ramp[0]), hi_(ramp[1]) {}

std::string PerFacePlyRecords::Head(std::size_t total_points) const {
  return PerFaceHead(Ramp{lo_, hi_}, total_points);
}

void PerFacePlyRecords::AppendVertices(std::string& out, std::size_t t) const {
  const std::size_t at = out.size();
  out.resize(at + kVertexBytes);
  char* end = PutFaceVertices(out.data() + at, world_, points_, t, Ramp{lo_, hi_});
  FLASHCOV_CHECK_EQ(static_cast<std::size_t>(end - out.data()), out.size());
}

void PerFacePlyRecords::AppendFace(std::string& out, std::size_t t, std::size_t index) const {
  const std::size_t at = out.size();
  out.resize(at + kFaceBytes);
  char* end = PutPerFaceFace(out.data() + at, world_, points_, t, index);
  FLASHCOV_CHECK_EQ(static_cast<std::size_t>(end - out.data()), out.size());
}

void CoveragePly(const World& world, const Evaluation& ev, const OutputSet::Sink& sink,
                 const CoveragePlyOptions& options, const ProgressFn& progress) {
  const Ramp ramp = CoveredRamp(ev.points, world.points.size());
  if (options.shared_vertices)
    SharedVertexPly(world, ev.points, ramp, sink, progress);
  else
    PerFacePly(world, ev.points, ramp, sink, progress);
}

}  // namespace flashcov
