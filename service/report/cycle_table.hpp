// A run's per-cycle summary as text a person reads in a terminal, and as CSV for a spreadsheet.
// Pure functions of the summary JSON (the object `boxdem summary` prints and the API serves).
#pragma once
#include <nlohmann/json.hpp>
#include <string>

namespace boxdem::report {

// Fixed-width columns: cycle, peak load, permanent settlement, resilient displacement, K,
// interface particles at min/max load, max and mean contact force, side and bottom wall force,
// and, for a pad run, the bypass fraction. An undefined value (null) prints as "-". Below the
// table: the run's validity with its reasons, and its warnings.
std::string cycle_table(const nlohmann::json& summary);

// Every numeric quantity of every cycle, one row a cycle, "cycle" first and the rest in name
// order; an undefined value is an empty field. RFC 4180 quoting for header names.
std::string cycle_csv(const nlohmann::json& summary);

}  // namespace boxdem::report
