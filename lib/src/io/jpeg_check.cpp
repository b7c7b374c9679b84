// JPEG damage checks (jpeg_check.hpp).
#include "io/jpeg_check.hpp"

#include "io/bytes.hpp"

#include <algorithm>
#include <array>
#include <csetjmp>
#include <cstdint>
#include <cstring>
#include <vector>
// jpeglib.h needs FILE and size_t declared first.
#include <cstddef>
#include <cstdio>
#include <jpeglib.h>
#include <jerror.h>

namespace circlecal {
namespace {

using io_detail::Bytes;
using io_detail::be;

// libjpeg's error manager for the decode: it counts the damage warnings and keeps the
// first message. Nothing is printed: output_message is silent.
struct JpegCheck {
  jpeg_error_mgr pub;
  std::jmp_buf jump;
  int damage = 0;
  bool fatal = false;
  char first[JMSG_LENGTH_MAX] = {};
};

bool is_damage_warning(int code) {
  switch (code) {
    case JWRN_ARITH_BAD_CODE:
    case JWRN_BOGUS_PROGRESSION:
    case JWRN_EXTRANEOUS_DATA:
    case JWRN_HIT_MARKER:
    case JWRN_HUFF_BAD_CODE:
    case JWRN_JPEG_EOF:
    case JWRN_MUST_RESYNC:
    case JWRN_NOT_SEQUENTIAL: return true;
    default: return false;
  }
}

void jpeg_check_emit(j_common_ptr c, int level) {
  auto* e = reinterpret_cast<JpegCheck*>(c->err);
  if (level != -1 || !is_damage_warning(e->pub.msg_code)) return;  // trace messages, benign warnings
  if (e->damage++ == 0) e->pub.format_message(c, e->first);
}

void jpeg_check_exit(j_common_ptr c) {
  auto* e = reinterpret_cast<JpegCheck*>(c->err);
  e->fatal = true;
  if (e->damage == 0) e->pub.format_message(c, e->first);
  std::longjmp(e->jump, 1);
}

void jpeg_check_silent(j_common_ptr) {}

// No C++ object with a destructor lives in this frame: longjmp leaves it. The pixels are
// kept only for the colour spaces read_image takes from here: grey (one component) and RGB
// (three); an abbreviated JPEG without Huffman tables (Motion JPEG), to which OpenCV adds
// its own, and CMYK are decoded for the check only.
void run_jpeg_decode(const unsigned char* data, unsigned long size, JpegCheck* e, cv::Mat* pixels) {
  jpeg_decompress_struct cinfo;
  std::memset(&cinfo, 0, sizeof cinfo);
  cinfo.err = jpeg_std_error(&e->pub);
  e->pub.emit_message = jpeg_check_emit;
  e->pub.error_exit = jpeg_check_exit;
  e->pub.output_message = jpeg_check_silent;
  if (setjmp(e->jump)) {
    *pixels = cv::Mat();  // empty and of no type (release() would keep CV_8UC3)
    jpeg_destroy_decompress(&cinfo);
    return;
  }
  jpeg_create_decompress(&cinfo);
  jpeg_mem_src(&cinfo, data, size);
  jpeg_read_header(&cinfo, TRUE);
  bool has_tables = false;
  for (int t = 0; t < NUM_HUFF_TBLS; ++t) has_tables |= cinfo.dc_huff_tbl_ptrs[t] || cinfo.ac_huff_tbl_ptrs[t];
  const bool keep = (has_tables || cinfo.arith_code) &&
                    (cinfo.out_color_space == JCS_GRAYSCALE || cinfo.out_color_space == JCS_RGB);
  jpeg_start_decompress(&cinfo);
  JSAMPROW scratch = nullptr;
  if (keep) {
    pixels->create(static_cast<int>(cinfo.output_height), static_cast<int>(cinfo.output_width),
                   CV_8UC(cinfo.output_components));
  } else {
    scratch = (*cinfo.mem->alloc_sarray)(reinterpret_cast<j_common_ptr>(&cinfo), JPOOL_IMAGE,
                                         cinfo.output_width * static_cast<JDIMENSION>(cinfo.output_components), 1)[0];
  }
  while (cinfo.output_scanline < cinfo.output_height) {
    JSAMPROW row = keep ? pixels->ptr<unsigned char>(static_cast<int>(cinfo.output_scanline)) : scratch;
    jpeg_read_scanlines(&cinfo, &row, 1);
  }
  jpeg_finish_decompress(&cinfo);
  jpeg_destroy_decompress(&cinfo);
}

class HuffmanScanCheck {
 public:
  explicit HuffmanScanCheck(Bytes b) : b_(b) {}

  JpegScanCheck run() {
    const JpegScanCheck give_up;  // left to libjpeg
    std::size_t p = 2;
    int scans = 0;
    while (p + 2 <= b_.size()) {
      if (byte(p) != 0xFF) return give_up;  // libjpeg judges what precedes a marker
      while (p < b_.size() && byte(p) == 0xFF) ++p;
      if (p >= b_.size()) return give_up;
      const unsigned m = byte(p);
      if (m == 0xD9) return {scans > 0, ""};  // EOI
      if (p + 3 > b_.size()) return give_up;
      const std::size_t len = be(b_, p + 1, 2), seg = p + 3;
      if (len < 2 || p + 1 + len > b_.size()) return give_up;
      const Bytes data = b_.substr(seg, len - 2);
      if (m == 0xC0 || m == 0xC1) {
        if (width_ != 0 || !frame(data)) return give_up;  // one frame: the one whose size was checked
      } else if ((m >= 0xC2 && m <= 0xCF && m != 0xC4 && m != 0xC8 && m != 0xCC) || m == 0xDC) {
        return give_up;  // progressive, lossless, arithmetic; DNL
      } else if (m == 0xC4) {
        if (!tables(data)) return give_up;
      } else if (m == 0xDD) {
        if (data.size() < 2) return give_up;
        restart_interval_ = static_cast<int>(be(data, 0, 2));
      } else if (m == 0xDA) {
        if (width_ == 0) return give_up;
        ++scans;
        std::size_t end = seg + len - 2;
        const std::string why = scan(data, &end);
        if (why == kGiveUp) return give_up;
        if (!why.empty()) return {true, "scan " + std::to_string(scans) + ": " + why};
        p = end;
        continue;
      }
      p = seg + len - 2;
    }
    return give_up;  // no EOI: libjpeg reports the truncation
  }

 private:
  static constexpr const char* kGiveUp = "?";
  static constexpr int kLookBits = 9;
  struct Table {
    std::array<int, 17> maxcode{}, valptr{}, mincode{};
    // The codes of up to kLookBits bits, by the next kLookBits bits: length << 8 | symbol
    // (0: a longer code, or none).
    std::array<std::uint16_t, 1 << kLookBits> look{};
    std::vector<unsigned char> values;
    bool defined = false;
  };
  struct Component {
    int id = 0, h = 1, v = 1;
  };

  unsigned byte(std::size_t at) const { return static_cast<unsigned char>(b_[at]); }

  bool frame(Bytes d) {
    if (d.size() < 6) return false;
    height_ = static_cast<int>(be(d, 1, 2));
    width_ = static_cast<int>(be(d, 3, 2));
    const std::size_t n = static_cast<unsigned char>(d[5]);
    if (height_ == 0 || width_ == 0 || n == 0 || d.size() < 6 + 3 * n) return false;
    components_.clear();
    for (std::size_t i = 0; i < n; ++i) {
      const unsigned hv = static_cast<unsigned char>(d[7 + 3 * i]);
      Component c{static_cast<unsigned char>(d[6 + 3 * i]), static_cast<int>(hv >> 4), static_cast<int>(hv & 15)};
      if (c.h < 1 || c.h > 4 || c.v < 1 || c.v > 4) return false;
      hmax_ = std::max(hmax_, c.h);
      vmax_ = std::max(vmax_, c.v);
      components_.push_back(c);
    }
    return true;
  }

  bool tables(Bytes d) {
    std::size_t p = 0;
    while (p < d.size()) {
      if (d.size() - p < 17) return false;
      const unsigned tc = static_cast<unsigned char>(d[p]) >> 4, th = static_cast<unsigned char>(d[p]) & 15;
      if (tc > 1 || th > 3) return false;
      Table& t = (tc == 0 ? dc_ : ac_)[th];
      std::size_t total = 0;
      std::array<int, 17> counts{};
      for (int l = 1; l <= 16; ++l) total += counts[l] = static_cast<unsigned char>(d[p + l]);
      if (total > 256 || d.size() - p - 17 < total) return false;
      t.values.assign(d.begin() + static_cast<std::ptrdiff_t>(p + 17), d.begin() + static_cast<std::ptrdiff_t>(p + 17 + total));
      int code = 0, k = 0;
      for (int l = 1; l <= 16; ++l) {
        t.valptr[l] = k;
        t.mincode[l] = code;
        code += counts[l];
        k += counts[l];
        t.maxcode[l] = counts[l] ? code - 1 : -1;
        code <<= 1;
      }
      // Shortest code first, as decode() tries them (an invalid, over-full table may overlap).
      t.look.fill(0);
      for (int l = 1; l <= kLookBits; ++l)
        for (int c = t.mincode[l]; c <= t.maxcode[l] && c < (1 << l); ++c) {
          const int shift = kLookBits - l;
          const unsigned char symbol = t.values[static_cast<std::size_t>(t.valptr[l] + c - t.mincode[l])];
          const auto e = static_cast<std::uint16_t>(l << 8 | symbol);
          for (int k = 0; k < (1 << shift); ++k) {
            std::uint16_t& slot = t.look[static_cast<std::size_t>((c << shift) | k)];
            if (slot == 0) slot = e;
          }
        }
      t.defined = true;
      p += 17 + total;
    }
    return true;
  }

  // Bits of the entropy-coded segment from `pos_`: 0xFF00 is a data 0xFF; any other
  // 0xFFxx is a marker, where the bits end. Up to 64 bits are held in acc_ (the next bit
  // first); pos_ is the next byte not yet taken into it.
  void fill() {
    while (nbits_ <= 56 && pos_ < b_.size()) {
      const unsigned v = byte(pos_);
      if (v == 0xFF) {
        if (pos_ + 1 >= b_.size() || byte(pos_ + 1) != 0x00) return;  // a marker
        ++pos_;
      }
      ++pos_;
      acc_ |= static_cast<std::uint64_t>(v) << (56 - nbits_);
      nbits_ += 8;
    }
  }
  bool skip_bits(int n) {
    if (nbits_ < n) fill();
    if (nbits_ < n) return false;
    acc_ <<= n;
    nbits_ -= n;
    return true;
  }
  // The symbol, or -1 at a marker, -2 for a code not in the table.
  int decode(const Table& t) {
    if (nbits_ < 16) fill();
    const int have = std::min(nbits_, 16);
    const unsigned peek = static_cast<unsigned>(acc_ >> 48);
    if (have >= kLookBits) {
      const std::uint16_t e = t.look[peek >> (16 - kLookBits)];
      if (e != 0) {
        const int l = e >> 8;
        acc_ <<= l;
        nbits_ -= l;
        return e & 0xFF;
      }
    }
    for (int l = 1; l <= 16; ++l) {
      if (l > have) return -1;
      const int code = static_cast<int>(peek >> (16 - l));
      if (t.maxcode[l] >= 0 && code <= t.maxcode[l] && code >= t.mincode[l]) {
        acc_ <<= l;
        nbits_ -= l;
        return t.values[static_cast<std::size_t>(t.valptr[l] + code - t.mincode[l])];
      }
    }
    return -2;
  }
  std::string block(const Table& dc, const Table& ac) {
    const int s = decode(dc);
    if (s == -1) return "premature end of the Huffman-coded data";
    if (s < 0 || s > 15) return "bad Huffman code";
    if (!skip_bits(s)) return "premature end of the Huffman-coded data";
    for (int k = 1; k < 64;) {
      const int rs = decode(ac);
      if (rs == -1) return "premature end of the Huffman-coded data";
      if (rs < 0) return "bad Huffman code";
      const int r = rs >> 4, size = rs & 15;
      if (size == 0) {
        if (r != 15) break;  // end of block
        k += 16;
      } else {
        k += r;
        if (k > 63) return "more than 64 coefficients in a block";
        if (!skip_bits(size)) return "premature end of the Huffman-coded data";
        ++k;
      }
    }
    return "";
  }
  // After an interval or the scan: the unread bits are the last byte's padding, and a
  // marker follows. Returns the number of whole data bytes before it.
  std::size_t left_over() {
    std::size_t n = static_cast<std::size_t>(nbits_ / 8);  // whole bytes taken but not read
    acc_ = 0;
    nbits_ = 0;
    while (pos_ < b_.size()) {
      if (byte(pos_) == 0xFF && pos_ + 1 < b_.size() && byte(pos_ + 1) != 0x00) break;
      pos_ += byte(pos_) == 0xFF ? 2 : 1;
      ++n;
    }
    return n;
  }

  std::string scan(Bytes d, std::size_t* end) {
    if (d.empty()) return kGiveUp;
    const std::size_t ns = static_cast<unsigned char>(d[0]);
    if (ns == 0 || ns > 4 || d.size() < 1 + 2 * ns + 3) return kGiveUp;
    struct Member {
      const Component* c;
      const Table *dc, *ac;
    };
    std::vector<Member> members;
    for (std::size_t i = 0; i < ns; ++i) {
      const int id = static_cast<unsigned char>(d[1 + 2 * i]);
      const unsigned t = static_cast<unsigned char>(d[2 + 2 * i]);
      const auto c = std::find_if(components_.begin(), components_.end(), [&](const Component& x) { return x.id == id; });
      if (c == components_.end() || (t >> 4) > 3 || (t & 15) > 3) return kGiveUp;
      const Table &dc = dc_[t >> 4], &ac = ac_[t & 15];
      if (!dc.defined || !ac.defined) return kGiveUp;
      members.push_back({&*c, &dc, &ac});
    }
    auto ceil_div = [](long a, long b) { return (a + b - 1) / b; };
    long mcus = 0;
    if (ns == 1) {
      const Component& c = *members[0].c;
      mcus = ceil_div(ceil_div(static_cast<long>(width_) * c.h, hmax_), 8) *
             ceil_div(ceil_div(static_cast<long>(height_) * c.v, vmax_), 8);
    } else {
      mcus = ceil_div(width_, 8L * hmax_) * ceil_div(height_, 8L * vmax_);
    }
    pos_ = *end;
    acc_ = 0;
    nbits_ = 0;
    int next_rst = 0;
    for (long m = 0; m < mcus; ++m) {
      if (restart_interval_ > 0 && m > 0 && m % restart_interval_ == 0) {
        if (const std::size_t n = left_over())
          return std::to_string(n) + " bytes left over before restart marker " + std::to_string(m / restart_interval_) +
                 " (the Huffman decoder lost step)";
        while (pos_ + 2 < b_.size() && byte(pos_ + 1) == 0xFF) ++pos_;  // fill bytes
        if (pos_ + 1 >= b_.size() || byte(pos_ + 1) != 0xD0u + static_cast<unsigned>(next_rst))
          return "restart marker " + std::to_string(m / restart_interval_) + " missing or out of order";
        next_rst = (next_rst + 1) % 8;
        pos_ += 2;
      }
      for (const Member& x : members) {
        const int blocks = ns == 1 ? 1 : x.c->h * x.c->v;
        for (int k = 0; k < blocks; ++k) {
          const std::string why = block(*x.dc, *x.ac);
          if (!why.empty()) return why + " in MCU " + std::to_string(m + 1) + " of " + std::to_string(mcus);
        }
      }
    }
    if (const std::size_t n = left_over())
      return std::to_string(n) + " bytes left over after the last block (the Huffman decoder lost step)";
    *end = pos_;
    return "";
  }

  Bytes b_;
  int width_ = 0, height_ = 0, hmax_ = 1, vmax_ = 1, restart_interval_ = 0;
  std::vector<Component> components_;
  std::array<Table, 4> dc_, ac_;
  std::size_t pos_ = 0;
  std::uint64_t acc_ = 0;
  int nbits_ = 0;
};

}  // namespace

JpegScanCheck jpeg_scan_damage(std::string_view bytes) { return HuffmanScanCheck(bytes).run(); }

JpegDecode jpeg_decode(std::string_view b) {
  JpegDecode out;
  JpegCheck e;
  run_jpeg_decode(reinterpret_cast<const unsigned char*>(b.data()), static_cast<unsigned long>(b.size()), &e, &out.pixels);
  std::string why;
  if (e.damage > 0 || e.fatal) {
    why = "libjpeg: " + std::string(e.first);
    if (e.damage > 1) why += "; " + std::to_string(e.damage - 1) + " more warning" + (e.damage > 2 ? "s" : "");
  }
  if (why.empty()) why = jpeg_scan_damage(b).damage;
  if (!why.empty()) out.damage = "truncated or corrupt JPEG data (" + why + ")";
  return out;
}

}  // namespace circlecal
