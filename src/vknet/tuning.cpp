#include "tuning.hpp"

#include <chrono>
#include <cstdio>
#include <fstream>
#include <sstream>

#include "dlsd/error.hpp"
#include "dlsd_shaders_unet/spirv.hpp"

namespace dlsd::vknet {

namespace fs = std::filesystem;

namespace {
constexpr const char* kMagic = "deeplsd-vk tuning 1";

uint64_t fnv1a(const void* data, size_t n, uint64_t h = 1469598103934665603ull) {
  const auto* p = static_cast<const unsigned char*>(data);
  for (size_t i = 0; i < n; ++i) h = (h ^ p[i]) * 1099511628211ull;
  return h;
}
uint64_t fnv1a(const std::string& s, uint64_t h = 1469598103934665603ull) {
  return fnv1a(s.data(), s.size(), h);
}
std::string hex(uint64_t v) {
  char b[17];
  std::snprintf(b, sizeof b, "%016llx", static_cast<unsigned long long>(v));
  return b;
}

ConvVariant variant_by_name(const std::string& n) {
  for (int i = 0; i < kConvVariants; ++i)
    if (n == conv_variant_name(static_cast<ConvVariant>(i))) return static_cast<ConvVariant>(i);
  return ConvVariant::Auto;
}

std::string shape_text(const ConvShape& s) {
  return std::to_string(s.cin) + " " + std::to_string(s.cin4) + " " + std::to_string(s.cout4) + " " +
         std::to_string(s.w) + " " + std::to_string(s.h);
}

// The body of a cache file (everything before the checksum line).
std::string body_text(const std::string& key, const std::vector<TuneEntry>& entries) {
  std::ostringstream o;
  o << kMagic << "\n"
    << "key " << key << "\n";
  char ms[32];
  for (const auto& e : entries) {
    o << "shape " << shape_text(e.shape) << " " << conv_variant_name(e.variant);
    for (const auto& [v, t] : e.ms) {
      std::snprintf(ms, sizeof ms, "%.6g", t);
      o << " " << conv_variant_name(v) << "=" << ms;
    }
    o << "\n";
  }
  return o.str();
}

// Parses a whole file; false with `why` on any defect.
bool parse(const std::string& text, const std::string& key, std::vector<TuneEntry>* out, std::string* why) {
  const size_t cs = text.rfind("checksum ");
  if (cs == std::string::npos || (cs > 0 && text[cs - 1] != '\n')) return *why = "no checksum line", false;
  const std::string body = text.substr(0, cs);
  std::string sum = text.substr(cs + 9);
  while (!sum.empty() && (sum.back() == '\n' || sum.back() == '\r')) sum.pop_back();
  if (sum != hex(fnv1a(body))) return *why = "checksum mismatch (corrupt file)", false;
  std::istringstream in(body);
  std::string line;
  if (!std::getline(in, line) || line != kMagic) return *why = "not a deeplsd-vk tuning file", false;
  if (!std::getline(in, line) || line != "key " + key)
    return *why = "stale: written for another device, driver, shader build or tile shape", false;
  std::vector<TuneEntry> entries;
  while (std::getline(in, line)) {
    std::istringstream ls(line);
    std::string word, name;
    TuneEntry e;
    ConvShape& s = e.shape;
    if (!(ls >> word >> s.cin >> s.cin4 >> s.cout4 >> s.w >> s.h >> name) || word != "shape")
      return *why = "bad line '" + line + "'", false;
    e.variant = variant_by_name(name);
    if (s.cin < 1 || s.cin4 < (s.cin + 3) / 4 || s.cout4 < 1 || s.w < 1 || s.h < 1 ||
        !variant_fits(e.variant, s))
      return *why = "line '" + line + "': variant " + name + " cannot run this shape", false;
    while (ls >> word) {
      const size_t eq = word.find('=');
      const ConvVariant v = variant_by_name(word.substr(0, eq == std::string::npos ? 0 : eq));
      if (eq == std::string::npos || v == ConvVariant::Auto) return *why = "bad timing '" + word + "'", false;
      e.ms.emplace_back(v, std::strtod(word.c_str() + eq + 1, nullptr));
    }
    for (const auto& o : entries)
      if (o.shape == s) return *why = "shape listed twice: '" + line + "'", false;
    entries.push_back(std::move(e));
  }
  *out = std::move(entries);
  return true;
}
}  // namespace

bool variant_fits(ConvVariant v, const ConvShape& s) {
  if (static_cast<int>(v) < 0 || static_cast<int>(v) >= kConvVariants) return false;
  if (v == ConvVariant::Flat8x3c4In1) return s.cin == 1 && s.cin4 == 1;
  return v == ConvVariant::Flat8x3c4Ssbo || conv_is_tiled(v);
}

std::vector<ConvVariant> tune_candidates(const ConvShape& s, bool ssbo_ok) {
  if (!ssbo_ok) return {};
  return {choose_conv(s.cin, s.cin4, s.cout4, s.w, s.h, true), ConvVariant::TiledP1, ConvVariant::TiledP2,
          ConvVariant::TiledP4};
}

std::string tuning_key(const rt::DeviceInfo& d, bool fp16) {
  // The shaders a choice can name: a rebuilt shader invalidates the timings.
  uint64_t h = 1469598103934665603ull;
  for (const auto& code :
       {shaders::conv3x3_r3c4s(), shaders::conv3x3_r3c4i1(), shaders::conv3x3_tiled(),
        shaders::conv3x3_r3c4s_h(), shaders::conv3x3_r3c4i1_h(), shaders::conv3x3_tiled_h()})
    h = fnv1a(code.data(), code.size_bytes(), h);
  std::ostringstream o;
  o << "device=" << d.name << ";vendor=" << d.vendor_id << ";id=" << d.device_id
    << ";driver=" << d.driver_version << ";info=" << d.driver_info << ";api=" << d.api_string()
    << ";precision=" << (fp16 ? "fp16" : "fp32") << ";spirv=" << hex(h) << ";tiles=";
  for (uint32_t px = 1; px <= 4; px *= 2) {
    const TileConfig t = tile_config(d, px);
    o << t.tw << "x" << t.th << "x" << t.px << (px < 4 ? "," : "");
  }
  std::string key = o.str();
  for (char& c : key)
    if (c == '\n' || c == '\r') c = ' ';
  return key;
}

fs::path tuning_file(const fs::path& dir, const rt::DeviceInfo& d, bool fp16) {
  if (dir.empty()) return {};
  const std::string id = d.name + "/" + std::to_string(d.vendor_id) + "/" + std::to_string(d.device_id);
  return dir / ("tuning-" + hex(fnv1a(id)) + (fp16 ? "-fp16" : "-fp32") + ".txt");
}

bool TuningCache::load(std::string* why) {
  entries_.clear();
  std::string reason;
  if (file_.empty()) {
    reason = "no cache file";
  } else {
    std::ifstream f(file_, std::ios::binary);
    if (!f) {
      reason = "no file " + file_.string();
    } else {
      std::ostringstream ss;
      ss << f.rdbuf();
      std::vector<TuneEntry> e;
      if (parse(ss.str(), key_, &e, &reason)) {
        entries_ = std::move(e);
        return true;
      }
    }
  }
  if (why) *why = reason;
  return false;
}

const TuneEntry* TuningCache::find(const ConvShape& s) const {
  for (const auto& e : entries_)
    if (e.shape == s) return &e;
  return nullptr;
}

void TuningCache::put(TuneEntry e) {
  for (auto& o : entries_)
    if (o.shape == e.shape) {
      o = std::move(e);
      return;
    }
  entries_.push_back(std::move(e));
}

void TuningCache::save() const {
  if (file_.empty()) return;
  std::error_code ec;
  fs::create_directories(file_.parent_path(), ec);
  const std::string body = body_text(key_, entries_);
  const fs::path tmp = file_.string() + ".tmp";
  {
    std::ofstream f(tmp, std::ios::binary | std::ios::trunc);
    f << body << "checksum " << hex(fnv1a(body)) << "\n";
    if (!f) fail(ErrorKind::Input, "cannot write the tuning cache " + tmp.string());
  }
  fs::rename(tmp, file_, ec);
  if (ec) fail(ErrorKind::Input, "cannot write the tuning cache " + file_.string() + ": " + ec.message());
}

TuneEntry tune_conv(const rt::Context& ctx, const Kernels& k, const DevTensor& in, const DevTensor& out,
                    const ConvParams& p, int repeats) {
  TuneEntry e;
  e.shape = {p.cin, p.cin4, p.cout4, in.w, in.h};
  const uint64_t plane = static_cast<uint64_t>(in.w + 2) * static_cast<uint64_t>(in.h + 2) * out.texel_bytes;
  const bool ssbo_ok = 2 * plane + k.storage_align <= k.max_storage_range;
  double best = 0;
  for (const ConvVariant v : tune_candidates(e.shape, ssbo_ok)) {
    rt::CommandList cl(ctx);
    ConvParams q = p;
    q.variant = v;
    record_conv(cl, k, in, out, q, "tune");
    // Warm-up (pipeline caches, first touch of memory); a candidate already 3x slower than the
    // best keeps that time without repeats (on lavapipe the tiled variants are 40-300x slower).
    cl.run();
    double ms = 0;
    for (const auto& t : cl.timings()) ms += t.ms;
    const bool hopeless = e.variant != ConvVariant::Auto && !cl.timings().empty() && ms > 3 * best;
    for (int r = 0; r < repeats && !hopeless; ++r) {
      const auto t0 = std::chrono::steady_clock::now();
      cl.run();
      double gpu = 0;
      for (const auto& t : cl.timings()) gpu += t.ms;
      if (cl.timings().empty())
        gpu = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
      ms = r == 0 ? gpu : std::min(ms, gpu);
    }
    e.ms.emplace_back(v, ms);
    if (e.variant == ConvVariant::Auto || ms < best) {
      e.variant = v;
      best = ms;
    }
  }
  return e;
}

std::vector<std::string> describe_tuning(const std::string& dir, const rt::DeviceInfo& d) {
  std::vector<std::string> lines;
  for (const bool fp16 : {false, true}) {
    TuningCache c(tuning_file(dir, d, fp16), tuning_key(d, fp16));
    std::string why;
    if (!c.load(&why)) {
      lines.push_back(std::string(fp16 ? "fp16" : "fp32") + ": no valid tuning (" + why + ")");
      continue;
    }
    lines.push_back(std::string(fp16 ? "fp16" : "fp32") + ": " + c.file().string() + ", " +
                    std::to_string(c.entries().size()) + " layer shapes");
    char b[64];
    for (const auto& e : c.entries()) {
      std::string l = "  " + std::to_string(e.shape.cin) + "->" + std::to_string(e.shape.cout4 * 4) +
                      " ch at " + std::to_string(e.shape.w) + "x" + std::to_string(e.shape.h) + ": " +
                      conv_variant_name(e.variant) + " (";
      for (size_t i = 0; i < e.ms.size(); ++i) {
        std::snprintf(b, sizeof b, "%s%s %.3f ms", i ? ", " : "", conv_variant_name(e.ms[i].first),
                      e.ms[i].second);
        l += b;
      }
      lines.push_back(l + ")");
    }
  }
  return lines;
}

}  // namespace dlsd::vknet
