#include "sim/scenario.hpp"

#include <fmt/format.h>
#include <toml++/toml.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <numbers>
#include <random>
#include <set>
#include <sstream>

#include "geometry/pose2.hpp"
#include "hal/input_file.hpp"

namespace forklift::sim {

namespace {

using geometry::kDegToRad;

[[noreturn]] void fail_at(const std::string& file, const toml::source_region& where,
                          const std::string& message) {
  throw ScenarioError(file, where.begin.line == 0 ? 1 : where.begin.line,
                      where.begin.column == 0 ? 1 : where.begin.column, message);
}

// One table of the scenario. Tracks the keys read so that a typo is reported, never ignored.
class Table {
 public:
  Table(const toml::table& table, std::string name, const std::string& file)
      : table_(table), name_(std::move(name)), file_(file) {}

  [[nodiscard]] const toml::node* node(const char* key) {
    seen_.insert(key);
    return table_.get(key);
  }

  void number(const char* key, double& out) {
    const toml::node* n = node(key);
    if (n == nullptr) return;
    if (!n->is_number()) type_error(*n, key, "a number");
    out = *n->value<double>();
    if (!std::isfinite(out)) fail(n->source(), fmt::format("'{}' must be finite", qualified(key)));
  }
  // Angles are written in degrees (key ends in _deg) and kept in radians.
  void degrees(const char* key, double& out_rad) {
    double deg = out_rad / kDegToRad;
    number(key, deg);
    out_rad = deg * kDegToRad;
  }
  void non_negative(const char* key, double& out) {
    number(key, out);
    if (const toml::node* n = table_.get(key); n != nullptr && out < 0.0) {
      fail(n->source(), fmt::format("'{}' must be >= 0", qualified(key)));
    }
  }
  void positive(const char* key, double& out) {
    number(key, out);
    if (const toml::node* n = table_.get(key); n != nullptr && !(out > 0.0)) {
      fail(n->source(), fmt::format("'{}' must be > 0", qualified(key)));
    }
  }
  void probability(const char* key, double& out) {
    number(key, out);
    if (const toml::node* n = table_.get(key); n != nullptr && (out < 0.0 || out > 1.0)) {
      fail(n->source(), fmt::format("'{}' must be within [0, 1]", qualified(key)));
    }
  }
  void boolean(const char* key, bool& out) {
    const toml::node* n = node(key);
    if (n == nullptr) return;
    if (!n->is_boolean()) type_error(*n, key, "a boolean");
    out = *n->value<bool>();
  }
  void unsigned_integer(const char* key, std::uint64_t& out) {
    const toml::node* n = node(key);
    if (n == nullptr) return;
    if (!n->is_integer()) type_error(*n, key, "an integer");
    const std::int64_t v = *n->value<std::int64_t>();
    if (v < 0) fail(n->source(), fmt::format("'{}' must be >= 0", qualified(key)));
    out = static_cast<std::uint64_t>(v);
  }
  // One of `choices`; returns its index (or `fallback` when absent).
  std::size_t choice(const char* key, std::initializer_list<const char*> choices,
                     std::size_t fallback) {
    const toml::node* n = node(key);
    if (n == nullptr) return fallback;
    if (!n->is_string()) type_error(*n, key, "a string");
    const std::string value = *n->value<std::string>();
    std::string listed;
    std::size_t i = 0;
    for (const char* c : choices) {
      if (value == c) return i;
      listed += fmt::format("{}\"{}\"", i == 0 ? "" : ", ", c);
      ++i;
    }
    fail(n->source(), fmt::format("'{}' = \"{}\" is not one of {}", qualified(key), value, listed));
  }
  // An array of exactly `size` numbers.
  template <std::size_t N>
  bool numbers(const char* key, std::array<double, N>& out) {
    const toml::node* n = node(key);
    if (n == nullptr) return false;
    const toml::array* array = n->as_array();
    if (array == nullptr || array->size() != N) {
      fail(n->source(), fmt::format("'{}' must be an array of {} numbers", qualified(key), N));
    }
    for (std::size_t i = 0; i < N; ++i) {
      const toml::node& element = (*array)[i];
      if (!element.is_number()) {
        fail(element.source(),
             fmt::format("'{}' must be an array of {} numbers", qualified(key), N));
      }
      out[i] = *element.value<double>();
    }
    return true;
  }
  // A [lo, hi] range; `scale` converts units (degrees to radians).
  void range(const char* key, std::optional<std::array<double, 2>>& out, double scale = 1.0) {
    std::array<double, 2> r{};
    if (!numbers(key, r)) return;
    if (r[0] > r[1]) {
      fail(table_.get(key)->source(),
           fmt::format("'{}' must be [low, high] with low <= high", qualified(key)));
    }
    out = std::array<double, 2>{r[0] * scale, r[1] * scale};
  }
  void require(const char* key) const {
    if (table_.get(key) == nullptr) {
      fail(table_.source(), fmt::format("missing required key '{}'", qualified(key)));
    }
  }
  void reject_unknown() const {
    for (const auto& [key, value] : table_) {
      if (seen_.count(std::string(key.str())) == 0) {
        fail(key.source(), fmt::format("unknown key '{}'", qualified(key.str())));
      }
    }
  }
  [[noreturn]] void fail(const toml::source_region& where, const std::string& message) const {
    fail_at(file_, where, message);
  }
  [[nodiscard]] std::string qualified(std::string_view key) const {
    return name_.empty() ? std::string(key) : fmt::format("{}.{}", name_, key);
  }
  [[nodiscard]] const toml::table& raw() const { return table_; }
  [[nodiscard]] const std::string& file() const { return file_; }

 private:
  [[noreturn]] void type_error(const toml::node& n, const char* key, const char* wanted) const {
    fail(n.source(), fmt::format("'{}' must be {}", qualified(key), wanted));
  }

  const toml::table& table_;
  std::string name_;
  const std::string& file_;
  std::set<std::string> seen_;
};

// The sub-table `name` of `parent`, or nullptr when absent; a non-table is an error.
const toml::table* sub_table(Table& parent, const char* name) {
  const toml::node* n = parent.node(name);
  if (n == nullptr) return nullptr;
  if (!n->is_table()) parent.fail(n->source(), fmt::format("'{}' must be a table", name));
  return n->as_table();
}

std::vector<FaceBlock> read_face(Table& t) {
  const toml::node* n = t.node("face");
  std::vector<FaceBlock> face;
  if (n == nullptr) return face;
  const toml::array* array = n->as_array();
  const auto bad = [&](const toml::node& at) {
    t.fail(at.source(), "'pallet.face' must be an array of [offset_m, block_width_m] pairs");
  };
  if (array == nullptr || array->empty()) bad(*n);
  for (const toml::node& element : *array) {
    const toml::array* pair = element.as_array();
    if (pair == nullptr || pair->size() != 2 || !(*pair)[0].is_number() ||
        !(*pair)[1].is_number()) {
      bad(element);
    }
    FaceBlock b{*(*pair)[0].value<double>(), *(*pair)[1].value<double>()};
    if (!(b.width_m > 0.0)) t.fail(element.source(), "'pallet.face' block widths must be > 0");
    face.push_back(b);
  }
  return face;
}

PalletSpec read_pallet(const toml::table& raw, const std::string& file) {
  Table t(raw, "pallet", file);
  PalletSpec p;
  p.type = static_cast<PalletType>(t.choice("type", {"epal", "gma", "custom"}, 0));
  t.require("x");
  t.require("y");
  t.number("x", p.x_m);
  t.number("y", p.y_m);
  t.degrees("yaw_deg", p.yaw_rad);
  p.on = static_cast<Support>(t.choice("on", {"ground", "truck"}, 0));
  t.non_negative("load_height", p.load_height_m);
  if (p.type == PalletType::kCustom) {
    for (const char* key : {"width", "depth", "height", "face"}) t.require(key);
    t.positive("width", p.width_m);
    t.positive("depth", p.depth_m);
    t.positive("height", p.height_m);
    const toml::node* face_node = raw.get("face");
    p.face = read_face(t);
    std::vector<FaceBlock> sorted = p.face;
    std::sort(sorted.begin(), sorted.end(),
              [](const FaceBlock& a, const FaceBlock& b) { return a.offset_m < b.offset_m; });
    for (std::size_t i = 0; i < sorted.size(); ++i) {
      const double lo = sorted[i].offset_m - sorted[i].width_m / 2.0;
      const double hi = sorted[i].offset_m + sorted[i].width_m / 2.0;
      if (lo < -p.width_m / 2.0 - 1e-9 || hi > p.width_m / 2.0 + 1e-9) {
        t.fail(face_node->source(), "'pallet.face' has a block outside the pallet width");
      }
      if (i > 0 && lo < sorted[i - 1].offset_m + sorted[i - 1].width_m / 2.0) {
        t.fail(face_node->source(), "'pallet.face' has overlapping blocks");
      }
    }
    if (p.height_m < 0.05) t.fail(raw.get("height")->source(), "'pallet.height' must be >= 0.05");
  } else {
    for (const char* key : {"width", "depth", "height", "face"}) {
      if (const toml::node* n = raw.get(key)) {
        t.fail(n->source(), fmt::format("'pallet.{}' is only for type = \"custom\"", key));
      }
    }
  }
  t.reject_unknown();
  return p;
}

TruckSpec read_truck(const toml::table& raw, const std::string& file) {
  Table t(raw, "truck", file);
  TruckSpec truck;
  t.positive("bed_height", truck.bed_height_m);
  t.positive("bed_length", truck.bed_length_m);
  t.positive("bed_width", truck.bed_width_m);
  t.number("x", truck.x_m);
  t.number("y", truck.y_m);
  t.degrees("yaw_deg", truck.yaw_rad);
  if (truck.bed_height_m < 0.4)
    t.fail(raw.get("bed_height")->source(), "'truck.bed_height' must be >= 0.4");
  t.reject_unknown();
  return truck;
}

ClutterBox read_clutter(const toml::table& raw, const std::string& file, std::size_t index) {
  Table t(raw, fmt::format("clutter[{}]", index), file);
  ClutterBox c;
  t.require("x");
  t.require("y");
  t.number("x", c.x_m);
  t.number("y", c.y_m);
  t.non_negative("z", c.z_m);
  t.degrees("yaw_deg", c.yaw_rad);
  t.positive("length", c.length_m);
  t.positive("width", c.width_m);
  t.positive("height", c.height_m);
  t.reject_unknown();
  return c;
}

void read_mount(Table& mounts, const char* name, Mount& m) {
  const toml::table* raw = sub_table(mounts, name);
  if (raw == nullptr) return;
  Table t(*raw, fmt::format("mounts.{}", name), mounts.file());
  t.number("x", m.x_m);
  t.number("y", m.y_m);
  t.number("z", m.z_m);
  t.degrees("roll_deg", m.roll_rad);
  t.degrees("pitch_deg", m.pitch_rad);
  t.degrees("yaw_deg", m.yaw_rad);
  t.reject_unknown();
}

void read_noise(const toml::table& raw, const std::string& file, NoiseSpec& n) {
  Table t(raw, "noise", file);
  t.non_negative("range_sigma_m", n.range_sigma_m);
  t.non_negative("range_sigma_far_m", n.range_sigma_far_m);
  t.probability("dropout", n.dropout);
  t.non_negative("weak_return_signal", n.weak_return_signal);
  t.probability("spurious_returns", n.spurious_returns);
  t.boolean("mixed_pixels", n.mixed_pixels);
  t.probability("mixed_pixel_probability", n.mixed_pixel_probability);
  t.positive("mixed_pixel_min_jump_m", n.mixed_pixel_min_jump_m);
  t.non_negative("extrinsic_yaw_sigma_deg", n.extrinsic_yaw_sigma_deg);
  t.non_negative("extrinsic_pitch_sigma_deg", n.extrinsic_pitch_sigma_deg);
  t.non_negative("extrinsic_roll_sigma_deg", n.extrinsic_roll_sigma_deg);
  t.non_negative("extrinsic_offset_sigma_m", n.extrinsic_offset_sigma_m);
  t.non_negative("near_limit_m", n.near_limit_m);
  t.positive("max_range_m", n.max_range_m);
  t.unsigned_integer("seed", n.seed);
  if (n.max_range_m > 60.0)
    t.fail(raw.get("max_range_m")->source(), "'noise.max_range_m' must be <= 60 (DMAX)");
  t.reject_unknown();
}

}  // namespace

Scenario parse_scenario(const std::string& text, const std::string& path) {
  toml::table root;
  try {
    root = toml::parse(text, path);
  } catch (const toml::parse_error& e) {
    fail_at(path, e.source(), std::string(e.description()));
  }
  Scenario s;
  s.path = path;
  Table top(root, "", path);

  if (const toml::table* raw = sub_table(top, "pallet")) s.pallet = read_pallet(*raw, path);
  if (const toml::table* raw = sub_table(top, "truck")) s.truck = read_truck(*raw, path);
  if (s.pallet && s.pallet->on == Support::kTruck && !s.truck) {
    fail_at(path, root.get("pallet")->source(), "'pallet.on' = \"truck\" needs a [truck] table");
  }

  if (const toml::node* n = top.node("clutter")) {
    const toml::array* array = n->as_array();
    if (array == nullptr)
      top.fail(n->source(), "'clutter' must be an array of tables ([[clutter]])");
    std::size_t i = 0;
    for (const toml::node& element : *array) {
      if (!element.is_table()) top.fail(element.source(), "'clutter' entries must be tables");
      s.clutter.push_back(read_clutter(*element.as_table(), path, i++));
    }
  }

  if (const toml::table* raw = sub_table(top, "start")) {
    Table t(*raw, "start", path);
    t.number("x", s.start.x_m);
    t.number("y", s.start.y_m);
    t.degrees("yaw_deg", s.start.yaw_rad);
    t.reject_unknown();
  }

  if (const toml::table* raw = sub_table(top, "mission")) {
    Table t(*raw, "mission", path);
    s.mission.action =
        static_cast<MissionAction>(t.choice("action", {"pickup", "place", "pickup-place"}, 0));
    if (t.numbers("voi", s.mission.voi) && !(s.mission.voi[2] > 0.0)) {
      t.fail(raw->get("voi")->source(), "'mission.voi' radius must be > 0");
    }
    s.mission.place_on = static_cast<Support>(t.choice("place_on", {"ground", "truck"}, 0));
    if (t.numbers("place_voi", s.mission.place_voi) && !(s.mission.place_voi[2] > 0.0)) {
      t.fail(raw->get("place_voi")->source(), "'mission.place_voi' radius must be > 0");
    }
    if (s.mission.action == MissionAction::kPlace) s.mission.place_voi = s.mission.voi;
    if (s.mission.place_on == Support::kTruck && !s.truck) {
      t.fail(raw->get("place_on")->source(), "'mission.place_on' = \"truck\" needs a [truck]");
    }
    t.reject_unknown();
  } else if (s.pallet) {
    // Without a mission the operator points at the pallet.
    s.mission.voi = {s.pallet->x_m, s.pallet->y_m, 1.0};
  }

  if (const toml::table* raw = sub_table(top, "noise")) read_noise(*raw, path, s.noise);

  if (const toml::table* raw = sub_table(top, "dynamics")) {
    Table t(*raw, "dynamics", path);
    DynamicsSpec& d = s.dynamics;
    t.probability("slip_ratio", d.slip_ratio);
    t.non_negative("slip_sigma", d.slip_sigma);
    t.degrees("side_slip_deg", d.side_slip_rad);
    t.non_negative("steering_lag_s", d.steering_lag_s);
    double band_deg = d.steering_dead_band_rad / kDegToRad;
    t.non_negative("steering_dead_band_deg", band_deg);
    d.steering_dead_band_rad = band_deg * kDegToRad;
    t.degrees("gyro_bias_dps", d.gyro_bias_radps);
    double noise_dps = d.gyro_noise_radps / kDegToRad;
    t.non_negative("gyro_noise_dps", noise_dps);
    d.gyro_noise_radps = noise_dps * kDegToRad;
    t.positive("encoder_counts_per_m", d.encoder_counts_per_m);
    t.reject_unknown();
  }

  if (const toml::table* raw = sub_table(top, "mounts")) {
    Table t(*raw, "mounts", path);
    read_mount(t, "tine", s.mounts.tine);
    read_mount(t, "left", s.mounts.left);
    read_mount(t, "right", s.mounts.right);
    t.reject_unknown();
  }

  if (const toml::table* raw = sub_table(top, "randomize")) {
    Table t(*raw, "randomize", path);
    t.range("pallet_x", s.randomize.pallet_x_m);
    t.range("pallet_y", s.randomize.pallet_y_m);
    t.range("pallet_yaw_deg", s.randomize.pallet_yaw_rad, kDegToRad);
    t.range("start_x", s.randomize.start_x_m);
    t.range("start_y", s.randomize.start_y_m);
    t.range("start_yaw_deg", s.randomize.start_yaw_rad, kDegToRad);
    t.range("bed_height", s.randomize.bed_height_m);
    RandomizeSpec& r = s.randomize;
    t.range("load_height", r.load_height_m);
    t.range("column_shift", r.column_shift_m);
    t.range("column_width_delta", r.column_width_delta_m);
    t.range("truck_x", r.truck_x_m);
    t.range("truck_y", r.truck_y_m);
    t.range("truck_yaw_deg", r.truck_yaw_rad, kDegToRad);
    t.range("pallet_from_edge", r.pallet_from_edge_m);
    t.range("pallet_along_edge", r.pallet_along_edge_m);
    t.range("place_voi_x", r.place_voi_x_m);
    t.range("place_voi_y", r.place_voi_y_m);
    t.range("slip_ratio", r.slip_ratio);
    t.range("side_slip_deg", r.side_slip_rad, kDegToRad);
    t.range("gyro_bias_dps", r.gyro_bias_radps, kDegToRad);
    t.range("support_offset", r.support_offset_m);
    for (const char* key :
         {"truck_x", "truck_y", "truck_yaw_deg", "pallet_from_edge", "pallet_along_edge"}) {
      if (const toml::node* n = raw->get(key); n != nullptr && !s.truck) {
        t.fail(n->source(), fmt::format("'randomize.{}' needs a [truck]", key));
      }
    }
    if (!s.pallet) {
      for (const char* key :
           {"pallet_x", "pallet_y", "pallet_yaw_deg", "load_height", "column_shift",
            "column_width_delta", "pallet_from_edge", "pallet_along_edge", "support_offset"}) {
        if (const toml::node* n = raw->get(key)) {
          t.fail(n->source(), fmt::format("'randomize.{}' needs a [pallet]", key));
        }
      }
    }
    if (const toml::node* n = raw->get("bed_height"); n != nullptr && !s.truck) {
      t.fail(n->source(), "'randomize.bed_height' needs a [truck]");
    }
    t.reject_unknown();
  }

  top.reject_unknown();
  return s;
}

Scenario load_scenario(const std::string& path) {
  if (auto problem = hal::input_file_problem(path, "scenario file", 1 << 20)) {
    throw ScenarioError(path, 1, 1, *problem);
  }
  std::ifstream in(path);
  if (!in) throw ScenarioError(path, 1, 1, "cannot open the scenario file");
  std::stringstream text;
  text << in.rdbuf();
  return parse_scenario(text.str(), path);
}

Scenario randomized(const Scenario& base, std::uint64_t seed) {
  Scenario s = base;
  std::mt19937_64 rng(seed);
  const auto draw = [&rng](const std::optional<std::array<double, 2>>& r, double& value) {
    if (!r) return;
    value = std::uniform_real_distribution<double>((*r)[0], (*r)[1])(rng);
  };
  // Drawn in a fixed order whatever is present, so one range does not shift the others' values.
  double pallet_x = 0.0, pallet_y = 0.0, pallet_yaw = 0.0, bed = 0.0;
  if (s.pallet) {
    pallet_x = s.pallet->x_m;
    pallet_y = s.pallet->y_m;
    pallet_yaw = s.pallet->yaw_rad;
  }
  if (s.truck) bed = s.truck->bed_height_m;
  draw(s.randomize.pallet_x_m, pallet_x);
  draw(s.randomize.pallet_y_m, pallet_y);
  draw(s.randomize.pallet_yaw_rad, pallet_yaw);
  draw(s.randomize.start_x_m, s.start.x_m);
  draw(s.randomize.start_y_m, s.start.y_m);
  draw(s.randomize.start_yaw_rad, s.start.yaw_rad);
  draw(s.randomize.bed_height_m, bed);
  if (s.pallet) {
    // The operator points at the pallet wherever it was drawn.
    s.mission.voi[0] += pallet_x - s.pallet->x_m;
    s.mission.voi[1] += pallet_y - s.pallet->y_m;
    s.pallet->x_m = pallet_x;
    s.pallet->y_m = pallet_y;
    s.pallet->yaw_rad = pallet_yaw;
  }
  if (s.truck) s.truck->bed_height_m = bed;
  s.noise.seed = seed;

  // The extensions, drawn after the contract's ranges (so those keep their values for a seed) and
  // from a stream of their own.
  std::mt19937_64 more(seed ^ 0x9e3779b97f4a7c15ULL);
  const auto extra = [&more](const std::optional<std::array<double, 2>>& r, double& value) {
    if (!r) return;
    value = std::uniform_real_distribution<double>((*r)[0], (*r)[1])(more);
  };
  const RandomizeSpec& r = s.randomize;
  // Drawn in the scenario's frame; a VOI on the bed then moves with the bed.
  extra(r.place_voi_x_m, s.mission.place_voi[0]);
  extra(r.place_voi_y_m, s.mission.place_voi[1]);
  if (s.truck) {
    const double old_x = s.truck->x_m, old_y = s.truck->y_m, old_yaw = s.truck->yaw_rad;
    extra(r.truck_x_m, s.truck->x_m);
    extra(r.truck_y_m, s.truck->y_m);
    extra(r.truck_yaw_rad, s.truck->yaw_rad);
    if (s.mission.place_on == Support::kTruck) {
      // A place on the bed: its VOI rides with the bed.
      const double c0 = std::cos(old_yaw), s0 = std::sin(old_yaw);
      const double dx = s.mission.place_voi[0] - old_x, dy = s.mission.place_voi[1] - old_y;
      const double along = c0 * dx + s0 * dy, across = -s0 * dx + c0 * dy;
      const double c1 = std::cos(s.truck->yaw_rad), s1 = std::sin(s.truck->yaw_rad);
      s.mission.place_voi[0] = s.truck->x_m + c1 * along - s1 * across;
      s.mission.place_voi[1] = s.truck->y_m + s1 * along + c1 * across;
    }
    if (s.pallet && s.pallet->on == Support::kTruck) {
      // The pallet rides with the bed: its pose on the bed kept, or drawn.
      const double c0 = std::cos(old_yaw), s0 = std::sin(old_yaw);
      const double dx = s.pallet->x_m - old_x, dy = s.pallet->y_m - old_y;
      double along = c0 * dx + s0 * dy, across = -s0 * dx + c0 * dy;
      const double rel_yaw = s.pallet->yaw_rad - old_yaw;
      extra(r.pallet_from_edge_m, along);
      extra(r.pallet_along_edge_m, across);
      const double c1 = std::cos(s.truck->yaw_rad), s1 = std::sin(s.truck->yaw_rad);
      const double nx = s.truck->x_m + c1 * along - s1 * across;
      const double ny = s.truck->y_m + s1 * along + c1 * across;
      s.mission.voi[0] += nx - s.pallet->x_m;
      s.mission.voi[1] += ny - s.pallet->y_m;
      s.pallet->x_m = nx;
      s.pallet->y_m = ny;
      s.pallet->yaw_rad = s.truck->yaw_rad + rel_yaw;
    }
  }
  if (s.pallet) {
    extra(r.load_height_m, s.pallet->load_height_m);
    for (std::size_t i = 0; i < 3; ++i) {
      extra(r.column_shift_m, s.pallet->column_shift_m[i]);
      extra(r.column_width_delta_m, s.pallet->column_width_delta_m[i]);
    }
    extra(r.support_offset_m, s.pallet->support_offset_m);
  }
  if (s.mission.action == MissionAction::kPlace) {
    s.mission.voi = s.mission.place_voi;
  }
  extra(r.slip_ratio, s.dynamics.slip_ratio);
  extra(r.side_slip_rad, s.dynamics.side_slip_rad);
  extra(r.gyro_bias_radps, s.dynamics.gyro_bias_radps);
  return s;
}

}  // namespace forklift::sim
