// HDF5 + XDMF snapshots and full-precision checkpoints.
#pragma once

#include <cstdint>
#include <stdexcept>
#include <string>
#include <vector>

#include "mps/particles.hpp"

namespace mps {

class IoError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// How the processes of a run share one file (src/io/file_share.hpp); nullptr: this
// process alone writes every particle. With a share, every process calls the writers
// below with its own particles (collective), and the file holds them all, in rank order.
class FileShare;

struct SnapshotInfo {
  double time = 0;
  long step = 0;
  double dt = 0;
};

// Writes OUT/snap_NNNNNN.h5 (one file per snapshot, NNNNNN = snapshot index) and keeps
// OUT/particles.xmf, a temporal collection over all snapshots, up to date. Each file is
// written to a temporary name and renamed, so a crash never leaves a damaged newest file.
class SnapshotWriter {
 public:
  // dim: 2 or 3 (position is always N x 3; z = 0 in 2D). first_index: index of the next
  // snapshot (non-zero when a restarted run continues an existing output folder).
  // share: kept by the caller while this writer lives; its root keeps the index.
  SnapshotWriter(std::string out_dir, int dim, int first_index = 0,
                 const FileShare* share = nullptr);
  // Returns the path of the file written.
  std::string write(const ParticleSet& particles, const SnapshotInfo& info);
  int count() const { return index_; }

 private:
  void write_xdmf() const;
  std::string dir_;
  int dim_;
  int index_;
  const FileShare& share_;
  struct Entry {
    std::string file;
    double time;
    std::size_t n;
  };
  std::vector<Entry> entries_;
};

// Everything a restarted run needs to continue bit-for-bit.
struct CheckpointState {
  long step = 0;
  double time = 0;
  double dt = 0;
  double next_output_time = 0;
  int snapshot_index = 0;
  double n0_density = 0, n0_gradient = 0, n0_laplacian = 0, lambda0 = 0;
  std::string case_text;  // the case file's text, overrides included
  std::string case_path;
  // One process's run with an engine that sorts when due: the positions of its last sort
  // (Solver::last_sort_positions), one per particle in the file's order; else empty.
  std::vector<Vec3> last_sort_positions;
};

// Full-precision state; written atomically (temporary name, then rename). With a share,
// every process passes the same state and its own particles.
void write_checkpoint(const std::string& path, const ParticleSet& particles,
                      const CheckpointState& state, const FileShare* share = nullptr);
// Throws IoError naming the file and the reason for missing, truncated or foreign files.
void read_checkpoint(const std::string& path, ParticleSet& particles, CheckpointState& state);

}  // namespace mps
