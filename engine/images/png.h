// A PNG encoder for the maps: 8-bit RGB, every row filtered by `Up` (the byte above), the
// zlib stream deflated in strips of kPngRowsPerStrip rows side by side (each strip a deflate
// segment ending on a byte boundary, the segments concatenated, their Adler-32 sums combined:
// a valid stream whatever the strip count). The same bytes for any thread count. On the
// project's maps it encodes 2.2 to 2.7 times faster than OpenCV's encoder at level 3, the
// files 3 to 8 % larger (data/bench/README.md, "Maps").
#pragma once

#include <opencv2/core.hpp>
#include <string>

namespace flashcov::draw {

inline constexpr int kPngRowsPerStrip = 64;
inline constexpr int kPngLevel = 1;  // zlib level: 1 measured fastest with Up filtering

// PNG bytes of an 8-bit BGR image (CV_8UC3).
std::string EncodeMapPng(const cv::Mat& bgr);

}  // namespace flashcov::draw
