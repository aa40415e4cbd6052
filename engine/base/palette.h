// The colours of flashcov's images and coloured meshes, in one place so that a sensor has the
// same colour in heatmap.png, sensor_<i>.png, after.png and sensors.ply, and tests can name the
// colour a pixel must have. RGB, 8 bits per channel. No OpenCV here (a habit of the code base:
// heavy dependencies at the edges).
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>

namespace flashcov {

using Rgb = std::array<std::uint8_t, 3>;

// One colour per sensor, cycled (a qualitative palette, Tableau-like, without its grey, which
// means "nothing" in every image).
inline constexpr std::array<Rgb, 12> kSensorPalette = {{{31, 119, 180},
                                                        {255, 127, 14},
                                                        {44, 160, 44},
                                                        {214, 39, 40},
                                                        {148, 103, 189},
                                                        {140, 86, 75},
                                                        {227, 119, 194},
                                                        {188, 189, 34},
                                                        {23, 190, 207},
                                                        {0, 64, 128},
                                                        {128, 64, 0},
                                                        {0, 110, 70}}};
inline Rgb SensorColour(std::size_t sensor) {
  return kSensorPalette[sensor % kSensorPalette.size()];
}

// Field `covered` (two clear colours, also for colour-blind readers: blue vs orange).
inline constexpr Rgb kCoveredColour = {0, 114, 178};
inline constexpr Rgb kUncoveredColour = {240, 180, 70};
// "No sensor sees this point" (coverage, sensor fields) and "not covered by this sensor"
// (per-sensor maps).
inline constexpr Rgb kNoSensorColour = {190, 190, 190};
// Per-sensor maps: the sensor's Voronoi cell where it does not cover (lighter than the rest).
inline constexpr Rgb kOwnCellColour = {226, 226, 226};
// Field `k`: k = 0 (not covered) is a light grey; k ≥ 1 use a sequential ramp (KColour).
inline constexpr Rgb kZeroKColour = {215, 215, 215};
// Field `reason`, indexed by Reason (evaluator.h): covered, occluded, view_angle, too_near,
// too_far, outside_fov, outside_beam (Okabe-Ito colours; outside_fov, usually most of a
// scene, in a quiet grey).
inline constexpr std::array<Rgb, 7> kReasonPalette = {{{0, 158, 115},
                                                       {213, 94, 0},
                                                       {204, 121, 167},
                                                       {240, 228, 66},
                                                       {0, 114, 178},
                                                       {200, 200, 200},
                                                       {86, 180, 233}}};
// Field `overview` (and coverage.ply): the points no sensor covers, in a muted tone per reason
// (indexed by Reason; the covered slot is unused: covered points take the coverage ramp up to
// kOverviewRampTop). Chosen so that in greyscale every tone is lighter than the ramp (CIE L*
// ≥ 71 against ≤ 62) and that under simulated deuteranopia and protanopia any two tones, and
// a tone and the ramp, differ by ΔE ≥ 10 (Palette.OverviewTonesStayDistinct).
inline constexpr std::array<Rgb, 7> kMutedReasonPalette = {{{57, 167, 125},
                                                            {232, 160, 118},
                                                            {222, 196, 160},
                                                            {246, 240, 160},
                                                            {138, 178, 228},
                                                            {228, 228, 228},
                                                            {184, 214, 242}}};
inline constexpr double kOverviewRampTop = 0.6;  // of the coverage ramp: dark purple to teal
// Image background (no surface below the pixel) and the map's frame.
inline constexpr Rgb kBackgroundColour = {255, 255, 255};

}  // namespace flashcov
