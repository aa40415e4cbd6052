// The georeferenced outputs of a scene with scene.crs (apps/README.md, "heatmap.tif,
// heatmap.pgw and sensors.geojson"): the map's fields as a GeoTIFF, a world file that places
// heatmap.png, and the sensors with their footprints as GeoJSON. They read the map's first hits
// (MapHits, the rays of heatmap.png) and cast none of their own. GDAL only here and in
// world/crs.cc.
//
// Frames: scene (file) coordinates after scale and up_axis are the CRS's (x the easting,
// y the northing); the map's pixel (column c, row r) covers the scene square
// [X0 + c res, X0 + (c + 1) res] × [Y1 − (r + 1) res, Y1 − r res], X0 = origin.x + layout.x0,
// Y1 = origin.y + layout.y1 (HeatmapLayout is local); its value is the field of the task point
// its ray hits at the square's centre.
#pragma once

#include <array>
#include <string>
#include <vector>

#include "engine/coverage/evaluator.h"
#include "engine/images/heatmap.h"
#include "engine/world/scene.h"
#include "engine/world/task_points.h"

namespace flashcov {

// heatmap.tif's bands, in order, as their descriptions name them.
inline constexpr std::array<const char*, 4> kGeoTiffBands = {"max_coverage", "k", "best_sensor",
                                                             "reason"};

// The GDAL geotransform of the map's pixel grid in scene coordinates: X = g[0] + col g[1],
// Y = g[3] + row g[5] at a pixel's top-left corner (g[2] = g[4] = 0, g[5] = −resolution).
std::array<double, 6> MapGeoTransform(const World& world, const HeatmapLayout& layout);

// heatmap.tif: float32 bands max_coverage (max_i C_i), k, best_sensor (−1 for none) and reason
// (its code, ReasonName in the band's metadata as reason_<code>=<name>) of the task point under
// each map pixel; NaN (the NoData value of every band) where the ray hits nothing. In the
// scene's CRS, deflate-compressed with the floating-point predictor, tiled 256 × 256. The
// same bytes for any thread count. Needs scene.crs. With `peers` (a world held in parts, `hits`
// its ComputeMapHits with them): every process calls it, each sends the values of the pixels
// whose point it owns, a strip at a time, and the root alone writes (the others get "").
std::string HeatmapGeoTiff(const Scene& scene, const World& world, const MapHits& hits,
                           const Evaluation& evaluation, const MapPeers* peers = nullptr);

// heatmap.pgw, the world file of heatmap.png: six lines A, D, B, E, C, F with image pixel
// (column i, row j) centred at X = A i + B j + C, Y = D i + E j + F; the map's pixels are the
// image's from (layout.left, layout.top) on, one to one, so that image pixel (left + c, top + r)
// is centred on map pixel (c, r). A = resolution, E = −resolution, B = D = 0.
std::string HeatmapWorldFile(const World& world, const HeatmapLayout& layout);

// sensors.geojson (RFC 7946: WGS 84 longitude, latitude; no crs member): per sensor a Point
// with kind `sensor`, index, model, position (scene CRS, m), rotation_deg, covered_area (m², as
// report.json), x, y, z (the scene CRS); then per sensor with a footprint on the map a
// MultiPolygon with kind `footprint`, index and area (m² in the scene CRS: its pixels × res²):
// the map pixels whose surface hit lies in its D_E (MapFootprintPixels, the outline the maps
// draw), as 4-connected polygons along the pixel edges, exterior rings counterclockwise and
// holes clockwise. Coordinates with 9 decimals (about 0.1 mm). Needs scene.crs. An InputError
// (scene.crs) when a point cannot be transformed to WGS 84.
std::string SensorsGeoJson(const Scene& scene, const World& world, const Evaluation& evaluation,
                           const MapHits& hits);

}  // namespace flashcov
