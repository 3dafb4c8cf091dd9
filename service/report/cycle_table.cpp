#include "service/report/cycle_table.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <set>
#include <sstream>
#include <vector>

namespace boxdem::report {

using nlohmann::json;

namespace {

struct Column {
  const char* key;
  const char* head;
  int digits;
};

std::string cell(const json& c, const Column& col) {
  const auto it = c.find(col.key);
  if (it == c.end() || !it->is_number()) return "-";
  if (it->is_number_integer()) return std::to_string(it->get<long long>());
  double v = it->get<double>();
  if (std::abs(v) < 0.5 * std::pow(10.0, -col.digits)) v = 0.0;  // no "-0.000"
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.*f", col.digits, v);
  return buf;
}

const json& cycles_of(const json& summary) {
  static const json kEmpty = json::array();
  const auto it = summary.find("cycles");
  return it != summary.end() && it->is_array() ? *it : kEmpty;
}

}  // namespace

std::string cycle_table(const json& summary) {
  std::vector<Column> cols = {{"cycle", "cycle", 0},
                              {"peak_force_kN", "peak kN", 2},
                              {"permanent_settlement_mm", "settle mm", 3},
                              {"resilient_displacement_mm", "resil. mm", 3},
                              {"stiffness_kN_per_mm", "K kN/mm", 2},
                              {"interface_particles_min_load", "iface min", 0},
                              {"interface_particles_max_load", "iface max", 0},
                              {"max_contact_force_N", "Fmax N", 0},
                              {"mean_contact_force_N", "Fmean N", 1},
                              {"side_wall_force_kN", "side kN", 2},
                              {"bottom_wall_force_kN", "bottom kN", 2}};
  const json& cycles = cycles_of(summary);
  const bool pad = std::any_of(cycles.begin(), cycles.end(), [](const json& c) {
    return c.value("pad_compression_mm", 0.0) != 0.0;
  });
  if (pad) cols.push_back({"sleeper_ballast_load_fraction", "bypass", 3});
  std::vector<std::vector<std::string>> rows;
  for (const json& c : cycles) {
    std::vector<std::string> row;
    for (const Column& col : cols) row.push_back(cell(c, col));
    rows.push_back(std::move(row));
  }
  std::vector<std::size_t> width;
  for (const Column& col : cols) width.push_back(std::string(col.head).size());
  for (const auto& row : rows) {
    for (std::size_t i = 0; i < row.size(); ++i) width[i] = std::max(width[i], row[i].size());
  }
  std::ostringstream o;
  auto put_row = [&](const std::vector<std::string>& row) {
    for (std::size_t i = 0; i < row.size(); ++i) {
      o << (i ? "  " : "") << std::string(width[i] - row[i].size(), ' ') << row[i];
    }
    o << "\n";
  };
  std::vector<std::string> head;
  for (const Column& col : cols) head.emplace_back(col.head);
  put_row(head);
  for (const auto& row : rows) put_row(row);
  if (rows.empty()) o << "(no cycles)\n";

  if (summary.contains("valid")) {
    o << "\nvalid: " << (summary.value("valid", false) ? "yes" : "no") << "\n";
    for (const json& r : summary.value("invalid_reasons", json::array())) {
      if (r.is_string()) o << "  - " << r.get<std::string>() << "\n";
    }
  }
  const json& warnings = summary.value("warnings", json::array());
  if (warnings.is_array() && !warnings.empty()) {
    o << "\nwarnings:\n";
    for (const json& w : warnings) {
      if (w.is_string()) o << "  - " << w.get<std::string>() << "\n";
    }
  }
  return o.str();
}

std::string cycle_csv(const json& summary) {
  const json& cycles = cycles_of(summary);
  std::set<std::string> keys;
  for (const json& c : cycles) {
    for (const auto& [k, v] : c.items()) {
      if (k != "cycle" && (v.is_number() || v.is_null())) keys.insert(k);
    }
  }
  auto quote = [](const std::string& s) {
    if (s.find_first_of(",\"\n") == std::string::npos) return s;
    std::string q = "\"";
    for (char ch : s) q += ch == '"' ? std::string("\"\"") : std::string(1, ch);
    return q + "\"";
  };
  std::ostringstream o;
  o << "cycle";
  for (const std::string& k : keys) o << "," << quote(k);
  o << "\n";
  for (const json& c : cycles) {
    const json cyc = c.value("cycle", json());
    o << (cyc.is_number() ? cyc.dump() : "");
    for (const std::string& k : keys) {
      o << ",";
      const auto it = c.find(k);
      if (it == c.end() || !it->is_number()) continue;
      if (it->is_number_integer()) {
        o << it->get<long long>();
      } else {
        char buf[40];
        std::snprintf(buf, sizeof buf, "%.17g", it->get<double>());
        o << buf;
      }
    }
    o << "\n";
  }
  return o.str();
}

}  // namespace boxdem::report
