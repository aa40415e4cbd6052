// heatmap.tif and heatmap.pgw (geo.h).
#include <gdal_priv.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <optional>

#include "engine/base/json.h"
#include "engine/geo/gdal_util.h"
#include "engine/geo/geo.h"
#include "engine/world/gdal_errors.h"
#include "sensors/error.h"

namespace flashcov {

namespace {

// Tiles of 256 × 256 pixels, written a row of tiles at a time: the memory of one such strip of
// four float bands, whatever the map's size.
constexpr int kTileSide = 256;
constexpr float kNoData = std::numeric_limits<float>::quiet_NaN();

// The four fields of the task point under each pixel of map rows [r0, r1), band after band;
// `none` where the pixel holds no point (of this part's).
void FillStrip(const MapHits& hits, const PointResults& pr, int r0, int r1, float none,
               std::vector<float>& strip) {
  const std::size_t W = static_cast<std::size_t>(hits.layout.map_width);
  const std::size_t band = W * static_cast<std::size_t>(r1 - r0);
  strip.assign(kGeoTiffBands.size() * band, none);
  for (std::size_t i = 0; i < band; ++i) {
    const std::uint32_t t = hits.point[static_cast<std::size_t>(r0) * W + i];
    if (t == kNoPoint) continue;
    strip[i] = static_cast<float>(pr.coverage[t]);
    strip[band + i] = static_cast<float>(pr.k[t]);
    strip[2 * band + i] = static_cast<float>(pr.Best(t));
    strip[3 * band + i] = static_cast<float>(pr.reason[t]);
  }
}

// A world held in parts: every part's strip merged on the root (each hit pixel's owner sent its
// values, the others zeros), NoData where nothing is hit.
void MergeStrip(const MapHits& hits, const MapPeers& peers, int r0, std::vector<float>& strip,
                std::vector<std::uint8_t>& bytes) {
  bytes.resize(strip.size() * sizeof(float));
  std::memcpy(bytes.data(), strip.data(), bytes.size());
  peers.OrToRoot(bytes);
  if (!peers.Root()) return;
  std::memcpy(strip.data(), bytes.data(), bytes.size());
  const std::size_t band = strip.size() / kGeoTiffBands.size();
  const std::size_t at = static_cast<std::size_t>(r0) * hits.layout.map_width;
  for (std::size_t i = 0; i < band; ++i)
    if (std::isnan(hits.z[at + i]))
      for (std::size_t b = 0; b < kGeoTiffBands.size(); ++b) strip[b * band + i] = kNoData;
}

// Band descriptions, NoData and the reason codes' names.
void DescribeBands(GDALDataset& ds) {
  for (int b = 0; b < static_cast<int>(kGeoTiffBands.size()); ++b) {
    GDALRasterBand* band = ds.GetRasterBand(b + 1);
    band->SetDescription(kGeoTiffBands[static_cast<std::size_t>(b)]);
    if (band->SetNoDataValue(kNoData) != CE_None) geo::FailGdal("heatmap.tif");
  }
  GDALRasterBand* reason = ds.GetRasterBand(static_cast<int>(kGeoTiffBands.size()));
  for (int r = 0; r < kReasonCount; ++r)
    reason->SetMetadataItem(("reason_" + std::to_string(r)).c_str(),
                            ReasonName(static_cast<Reason>(r)));
}

}  // namespace

std::array<double, 6> MapGeoTransform(const World& world, const HeatmapLayout& layout) {
  return {world.origin.x() + layout.x0,
          layout.resolution,
          0,
          world.origin.y() + layout.y1,
          0,
          -layout.resolution};
}

std::string HeatmapGeoTiff(const Scene& scene, const World& world, const MapHits& hits,
                           const Evaluation& evaluation, const MapPeers* peers) {
  FLASHCOV_CHECK(scene.crs.has_value());
  const HeatmapLayout& L = hits.layout;
  const PointResults& pr = evaluation.points;
  FLASHCOV_CHECK_EQ(pr.coverage.size(), world.points.size());
  // With peers, the root alone writes; each step that can fail there is agreed on.
  const bool writes = !peers || peers->Root();
  std::optional<QuietGdalErrors> quiet;
  std::optional<geo::MemFile> file;
  geo::DatasetPtr ds;
  RunAgreed(peers, [&] {
    if (!writes) return;
    geo::RegisterGdalDrivers();
    quiet.emplace();
    file.emplace(".tif");
    GDALDriver* gtiff = GetGDALDriverManager()->GetDriverByName("GTiff");
    if (!gtiff) geo::FailGdal("heatmap.tif (no GTiff driver)");
    const std::string tile = std::to_string(kTileSide);
    const std::string block_x = "BLOCKXSIZE=" + tile, block_y = "BLOCKYSIZE=" + tile;
    const char* options[] = {"COMPRESS=DEFLATE", "PREDICTOR=3",   "TILED=YES",
                             block_x.c_str(),    block_y.c_str(), "INTERLEAVE=BAND",
                             "NUM_THREADS=1",    nullptr};
    ds.reset(gtiff->Create(file->path().c_str(), L.map_width, L.map_height,
                           static_cast<int>(kGeoTiffBands.size()), GDT_Float32,
                           const_cast<char**>(options)));
    if (!ds) geo::FailGdal("heatmap.tif");
    std::array<double, 6> g = MapGeoTransform(world, L);
    const OGRSpatialReference srs = geo::SceneSrs(*scene.crs);
    if (ds->SetGeoTransform(g.data()) != CE_None || ds->SetSpatialRef(&srs) != CE_None)
      geo::FailGdal("heatmap.tif");
    DescribeBands(*ds);
  });
  std::vector<float> strip;
  std::vector<std::uint8_t> bytes;
  for (int r0 = 0; r0 < L.map_height; r0 += kTileSide) {
    const int r1 = std::min(L.map_height, r0 + kTileSide), rows = r1 - r0;
    RunAgreed(peers, [&] { FillStrip(hits, pr, r0, r1, peers ? 0.0f : kNoData, strip); });
    if (peers) MergeStrip(hits, *peers, r0, strip, bytes);
    RunAgreed(peers, [&] {
      if (!writes) return;
      if (ds->RasterIO(GF_Write, 0, r0, L.map_width, rows, strip.data(), L.map_width, rows,
                       GDT_Float32, static_cast<int>(kGeoTiffBands.size()), nullptr, 0, 0, 0,
                       nullptr) != CE_None)
        geo::FailGdal("heatmap.tif");
    });
  }
  std::string tif;
  RunAgreed(peers, [&] {
    if (!writes) return;
    ds.reset();  // closed: the file is complete
    if (CPLGetLastErrorType() == CE_Failure) geo::FailGdal("heatmap.tif");
    tif = file->Bytes("heatmap.tif");
  });
  return tif;
}

std::string HeatmapWorldFile(const World& world, const HeatmapLayout& layout) {
  const std::array<double, 6> g = MapGeoTransform(world, layout);
  const double res = layout.resolution;
  // The centre of image pixel (0, 0): map pixel (−left, −top).
  const double c = g[0] + (0.5 - layout.left) * res;
  const double f = g[3] + (layout.top - 0.5) * res;
  std::string out;
  for (const double v : {res, 0.0, 0.0, -res, c, f}) out += FormatNumber(v) + "\n";
  return out;
}

}  // namespace flashcov
