// XDMF 2 sidecars that let ParaView's legacy "XDMF Reader" show particle snapshots and contact
// force networks stored in a boxdem HDF5 file. The sidecar holds only light XML: every array stays
// in the HDF5 file and is referenced by path. Shapes and types are read from the HDF5 file while
// the XML is written, so a sidecar never references a dataset that is missing or the wrong shape.
#pragma once
#include <array>
#include <filesystem>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "solver/io/h5.hpp"

namespace boxdem::io {

// One array shown in ParaView. Its shape decides the XDMF attribute type: n or n x 1 -> Scalar,
// n x 3 -> Vector, n x 6 -> Tensor6 (symmetric), n x 9 -> Tensor.
struct XdmfField {
  std::string name;     // as ParaView lists it
  std::string dataset;  // HDF5 path, absolute or relative to the root
};

// Particles as points (Polyvertex, one vertex per particle). ParaView can draw them with a
// sphere glyph scaled by "radius".
struct ParticleSnapshot {
  double time = 0.0;
  std::string positions;          // n x 3 float64, the particle centres
  std::string radii;              // n float64; shown as "radius"
  std::vector<XdmfField> fields;  // per particle: n rows each
};

// A contact force network as lines (Polyline, 2 points per line) for Fig. 13 style plots.
struct ContactSnapshot {
  double time = 0.0;
  std::string points;             // m x 3 float64, line end points
  std::string connectivity;       // l x 2 integer, 0-based indices into points
  std::string force_magnitude;    // l float64; shown as "force_magnitude"
  std::vector<XdmfField> fields;  // per contact: l rows each
};

// An axis-aligned cuboid (the box, the sleeper) as one hexahedron. Its eight corners are written
// into the XML itself: a few numbers that the HDF5 file need not hold.
struct CuboidSnapshot {
  std::optional<double> time;  // none: the same at every time
  std::array<double, 3> lo{};
  std::array<double, 3> hi{};
};

// One block of cuboids: either a single snapshot without a time (a grid ParaView shows at every
// time) or snapshots that all have times (a temporal collection).
struct CuboidBlock {
  std::string name;  // as ParaView lists it; not "particles" or "contacts"
  std::vector<CuboidSnapshot> snapshots;
};

// Each non-empty list becomes one temporal collection ("particles", "contacts") in the Domain;
// ParaView offers them as separate blocks with the time steps given here. Each cuboid block
// follows them under its own name.
struct XdmfSeries {
  std::vector<ParticleSnapshot> particles;
  std::vector<ContactSnapshot> contacts;
  std::vector<CuboidBlock> cuboids;
};

// The XDMF document for `series`, whose datasets live in `h5` (an open file). `h5_reference` is
// the HDF5 file name as written into the XML, relative to the sidecar's directory (usually just
// the file name). Throws H5Error for a missing dataset or a wrong shape, std::invalid_argument for
// a reference that XDMF cannot express (it contains ':') or a malformed cuboid block (no
// snapshots, an untimed one among others, a corner not finite or lo above hi, a name repeated).
std::string xdmf_document(const Group& h5, std::string_view h5_reference, const XdmfSeries& series);

// Opens `h5_path` read-only, builds the document with the HDF5 file referenced relative to the
// sidecar's directory, and writes `xdmf_path` atomically.
void write_xdmf(const std::filesystem::path& xdmf_path, const std::filesystem::path& h5_path,
                const XdmfSeries& series);

// Escapes text for an XML attribute value or element content.
std::string xml_escape(std::string_view text);

}  // namespace boxdem::io
