#include "engine/images/png.h"

#include <zlib.h>

#include <cstdint>
#include <stdexcept>
#include <vector>

#include "engine/base/parallel.h"

namespace flashcov::draw {

namespace {

void Put32(std::string& out, std::uint32_t v) {
  const char b[4] = {static_cast<char>(v >> 24), static_cast<char>(v >> 16),
                     static_cast<char>(v >> 8), static_cast<char>(v)};
  out.append(b, 4);
}

// A chunk: length, type, data, CRC-32 of type and data.
void Chunk(std::string& out, const char type[4], const std::string& data) {
  Put32(out, static_cast<std::uint32_t>(data.size()));
  const std::size_t at = out.size();
  out.append(type, 4);
  out += data;
  Put32(out, static_cast<std::uint32_t>(
                 crc32(0, reinterpret_cast<const Bytef*>(out.data() + at), out.size() - at)));
}

// One strip: its rows filtered by Up (RGB from BGR), deflated as a raw segment; `last` ends
// the stream, the others end on a byte boundary (Z_SYNC_FLUSH). `adler` gets the strip's
// Adler-32 over the filtered bytes, `raw_size` their count.
std::string DeflateStrip(const cv::Mat& bgr, int r0, int r1, bool last, std::uint32_t& adler,
                         std::size_t& raw_size) {
  const int w = bgr.cols;
  const std::size_t stride = 3 * static_cast<std::size_t>(w) + 1;
  std::vector<unsigned char> raw(stride * static_cast<std::size_t>(r1 - r0));
  for (int r = r0; r < r1; ++r) {
    unsigned char* out = raw.data() + stride * static_cast<std::size_t>(r - r0);
    const unsigned char* row = bgr.ptr<unsigned char>(r);
    const unsigned char* above = r > 0 ? bgr.ptr<unsigned char>(r - 1) : nullptr;
    out[0] = 2;  // Up
    for (int c = 0; c < w; ++c)
      for (int k = 0; k < 3; ++k) {
        const int src = 3 * c + 2 - k;  // BGR to RGB
        out[1 + 3 * c + k] = static_cast<unsigned char>(row[src] - (above ? above[src] : 0));
      }
  }
  raw_size = raw.size();
  adler = static_cast<std::uint32_t>(adler32(1, raw.data(), static_cast<uInt>(raw.size())));
  z_stream z{};
  if (deflateInit2(&z, kPngLevel, Z_DEFLATED, -15, 8, Z_DEFAULT_STRATEGY) != Z_OK)
    throw std::runtime_error("PNG encoding failed (deflateInit2)");
  std::string out(deflateBound(&z, static_cast<uLong>(raw.size())) + 16, '\0');
  z.next_in = raw.data();
  z.avail_in = static_cast<uInt>(raw.size());
  z.next_out = reinterpret_cast<Bytef*>(out.data());
  z.avail_out = static_cast<uInt>(out.size());
  const int rc = deflate(&z, last ? Z_FINISH : Z_SYNC_FLUSH);
  out.resize(z.total_out);
  deflateEnd(&z);
  if (rc != (last ? Z_STREAM_END : Z_OK)) throw std::runtime_error("PNG encoding failed (deflate)");
  return out;
}

}  // namespace

std::string EncodeMapPng(const cv::Mat& bgr) {
  if (bgr.type() != CV_8UC3 || bgr.empty()) throw std::runtime_error("EncodeMapPng: not 8-bit BGR");
  const int h = bgr.rows;
  const std::size_t strips = BlockCount(static_cast<std::size_t>(h), kPngRowsPerStrip);
  std::vector<std::string> part(strips);
  std::vector<std::uint32_t> adler(strips);
  std::vector<std::size_t> size(strips);
  ParallelForBlocks(strips, [&](std::size_t s) {
    const int r0 = static_cast<int>(s) * kPngRowsPerStrip;
    const int r1 = std::min(h, r0 + kPngRowsPerStrip);
    part[s] = DeflateStrip(bgr, r0, r1, s + 1 == strips, adler[s], size[s]);
  });
  // The zlib stream: header (deflate, 32 KB window, level "fastest", check bits), the
  // segments, the Adler-32 of all filtered bytes.
  std::string idat = {static_cast<char>(0x78), static_cast<char>(0x01)};
  uLong sum = adler[0];
  for (std::size_t s = 0; s < strips; ++s) {
    idat += part[s];
    if (s > 0) sum = adler32_combine(sum, adler[s], static_cast<z_off_t>(size[s]));
  }
  Put32(idat, static_cast<std::uint32_t>(sum));

  std::string png("\x89PNG\r\n\x1a\n", 8);
  std::string ihdr;
  Put32(ihdr, static_cast<std::uint32_t>(bgr.cols));
  Put32(ihdr, static_cast<std::uint32_t>(h));
  ihdr += {8, 2, 0, 0, 0};  // 8 bits, RGB, deflate, filter method 0 (a type per row), no interlace
  Chunk(png, "IHDR", ihdr);
  Chunk(png, "IDAT", idat);
  Chunk(png, "IEND", "");
  return png;
}

}  // namespace flashcov::draw
