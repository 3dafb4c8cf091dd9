// `boxdem pad-test SPEC.json [-o OUT.h5] [--ballast-study]`: the pad's 1-D compression/tension
// test (solver/scenario/pad_test.hpp). Prints the figures as JSON on stdout and, with -o, writes
// the force-displacement curves (the paper's Fig. 8) to an HDF5 file. --ballast-study adds the
// ballast-pad contact study (pad_study.hpp) for the spec's pad. Exit codes: 0 done, 1 the run
// failed, 2 bad arguments or spec (each schema violation named by its JSON pointer).
#include <fstream>
#include <iostream>
#include <iterator>
#include <memory>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "service/cli/commands.hpp"
#include "service/cli/log.hpp"
#include "service/cli/read_input.hpp"
#include "service/cli/spec_check.hpp"
#include "solver/core/error.hpp"
#include "solver/scenario/pad_json.hpp"
#include "solver/scenario/pad_study.hpp"
#include "solver/scenario/pad_test.hpp"

namespace boxdem::cli {

namespace {

constexpr const char* kFooter =
    "SPEC: {\"pad\": \"soft\"|\"hard\"|\"table3\"|\"table4\"|{...}, \"patch\": {\"columns\": 20,\n"
    "       \"rows\": 20}|\"full\", \"max_stress_Pa\": 533333, \"modes\": [\"compression\",\n"
    "       \"tension\"], \"calibrate_to_N_per_mm3\": 0.092, ...}  (- reads stdin;\n"
    "       schemas/pad-test.schema.json has every field)\n"
    "Prints the figures as JSON on stdout. Exit codes: 0 done, 1 the run failed, 2 bad arguments\n"
    "or spec (every schema violation listed with its JSON pointer).";

class PadTestCommand : public Command {
 public:
  explicit PadTestCommand(CLI::App& app) : Command(app) {
    app.footer(kFooter);
    args_.require(args_.text("SPEC", spec_path, "the pad test's spec, or - for standard input"),
                  "SPEC");
    args_.text("-o,--output", out_path,
               "write the curves (datasets with units) and the figures to this HDF5 file");
    args_.flag("--ballast-study", study,
               "also compare the ballast-pad contact laws (modulus, indentation, step)");
  }

  int run() override;

 private:
  std::string spec_path, out_path;
  bool study = false;
};

int PadTestCommand::run() {
  const Log log("boxdem pad-test");
  nlohmann::json given;
  scenario::PadTestRequest request;
  try {
    given = nlohmann::json::parse(read_all(spec_path));
    if (report_schema_violations(given, "pad-test.schema.json", log, spec_path)) {
      return 2;
    }
    request = scenario::pad_test_request_from_json(given);
  } catch (const SpecError& e) {
    log.error(spec_path, ": ", e.pointer().empty() ? "/" : e.pointer(), ": ", e.detail());
    return 2;
  } catch (const nlohmann::json::exception& e) {
    log.error(spec_path, ": not valid JSON: ", e.what());
    return 2;
  } catch (const std::exception& e) {
    log.error(e.what());
    return 2;
  }

  try {
    nlohmann::json out;
    scenario::PadTestResult result;
    if (request.calibrate_to_N_per_mm3) {
      scenario::CalibrationResult c =
          scenario::calibrate_pad(*request.calibrate_to_N_per_mm3, request.test);
      out["calibration"] = scenario::to_json(c);
      result = std::move(c.last);
    } else {
      result = scenario::pad_test(request.test);
    }
    const nlohmann::json figures = scenario::to_json(result);
    out.update(figures);
    if (study) {
      scenario::BallastContactStudySpec s;
      s.pad_test = request.test;
      s.pad_test.pad = result.pad;
      nlohmann::json rows = nlohmann::json::array();
      for (const auto& row : scenario::ballast_contact_study(s))
        rows.push_back(scenario::to_json(row));
      out["ballast_contact_study"] = rows;
    }
    if (!out_path.empty()) scenario::write_pad_test_h5(out_path, given, result, out);
    std::cout << out.dump(2) << "\n";
  } catch (const SpecError& e) {
    log.error(spec_path, ": ", e.pointer().empty() ? "/" : e.pointer(), ": ", e.detail());
    return 2;
  } catch (const std::exception& e) {
    log.error(e.what());
    return 1;
  }
  return 0;
}

}  // namespace

std::unique_ptr<Command> make_pad_test(CLI::App& app) {
  return std::make_unique<PadTestCommand>(app);
}

}  // namespace boxdem::cli
