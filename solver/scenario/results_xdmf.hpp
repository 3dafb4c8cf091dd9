// The XDMF view of a box test's results file, for ParaView. A header of its own, free of Eigen:
// the HTTP server includes it after cpp-httplib, whose <resolv.h> defines `_res`, a name
// Eigen's headers use for a parameter.
#pragma once
#include <filesystem>
#include <string>
#include <string_view>

namespace boxdem::scenario {

// The XDMF document for a results file: the pebbles and contact network of each snapshot, the
// box's walls and the sleeper at each snapshot, every HDF5 reference naming `h5_reference` (a
// name relative to where the document will lie, beside the file: the sidecar gives the file's
// base name, the service the name its download carries). Read from the file alone, so it serves
// files of any format version. Throws io::H5Error or nlohmann::json::exception for a file that
// is not a box test's results.
std::string results_xdmf(const std::filesystem::path& file, std::string_view h5_reference);

}  // namespace boxdem::scenario
