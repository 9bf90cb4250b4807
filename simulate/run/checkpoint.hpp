// Checkpoint and resume of `simulate run` (docs/DESIGN.md §5, §10).
//
// Design (exact by construction):
// - The checkpoint file F (HDF5, schema vanecell.checkpoint/1) holds the raw engine state
//   (EngineState: rows in their current order, neighbour lists with springs and touch flags,
//   positions at the last rebuild, time, step counter, statistics), the schedule state
//   (phase, steady-state detector, shear-rate accumulators, sampling plan), the monitor rows
//   so far, and the number of sealed snapshot segments. Taking a checkpoint does not touch
//   the engine, so a checkpointed run follows the same trajectory as one that never
//   checkpoints, and checkpoints may be taken at wall-clock instants.
// - Snapshots of a checkpointed run go to segment files F.seg<k> (k = 0, 1, ...), one per
//   checkpoint interval that wrote any. A segment is written as F.seg<k>.tmp and renamed when
//   the interval ends; the checkpoint is then written as F.tmp and renamed. An HDF5 file is
//   never modified after it has been renamed, so whatever moment a run is killed at (even
//   inside a write), the last checkpoint and the segments it lists are intact.
// - At the end the output file is assembled from the segments (out.h5.tmp, renamed), then
//   the segments and the checkpoint are removed. Resuming continues from the checkpoint:
//   the steps after it are recomputed bit for bit (same thread count), so the datasets equal
//   those of an uninterrupted run.
// - Integrity (docs/DESIGN.md §10): the checkpoint carries a checksum of everything it holds
//   (FNV-1a 64 over the fields of Checkpoint), the version and physics variant of the engine,
//   its contact law and particle counts, and the checksum of every sealed segment. A
//   truncated or altered checkpoint, a foreign one (another scene, particle count, contact
//   model) and segments that do not match it are refused with one line saying which.
// - Under MPI every rank writes its own state (a new generation of files each time), then
//   rank 0 writes F naming the generation and the checksum of every rank's file, then the
//   previous generation is removed: F always names a complete set. A resume on as many
//   ranks gives each rank its state back (bit for bit); on another rank count the states are
//   joined (every particle and spring) and decomposed afresh (Engine::rejoin).
#pragma once
#include <map>
#include <string>
#include <vector>

#include "simulate/engine/engine.hpp"
#include "simulate/run/io.hpp"

namespace vc::sim {

inline constexpr const char* kCheckpointSchema = "vanecell.checkpoint/1";

struct Checkpoint {
  std::string scene;        // resolved scene TOML of the run
  std::string fingerprint;  // run options that must match on resume
  double dt = 0;
  EngineState engine;
  std::map<std::string, std::vector<double>>
      schedule;                        // records of the steady detector and shear estimator
  std::map<std::string, double> loop;  // the run loop's state, one named value each
  std::vector<MonitorRow> monitor;
  long segments = 0;        // sealed segment files F.seg0 .. F.seg<segments-1>
  double wall_seconds = 0;  // wall time of the run so far
  // what the state belongs to (checked on resume)
  std::string engine_version;          // git version of the simulate that wrote it
  std::string variant;                 // compiled physics variant of its engine
  std::string contact_law;             // name of its contact law
  long n_particles = 0;                // real particles of the engine state
  long init_particles = -1;            // particles of the --init file (-1: unknown)
  std::vector<uint64_t> segment_sums;  // checksum of each sealed segment, in order
  // a decomposed run (MPI, domain_mpi.hpp): F holds rank 0's engine state, F.g<generation>.r<k>
  // (domain_path) the state of rank k, a complete Checkpoint whose checksum() is domain_sums[k-1]
  long ranks = 1;
  long generation = 0;
  std::vector<uint64_t> domain_sums;
};

/// The file of rank k's state in generation g of checkpoint F (F.g<g>.r<k>).
std::string domain_path(const std::string& ckpt, long generation, long k);

/// Checksum of every field of a checkpoint (FNV-1a 64); stored in the file, checked on reading.
uint64_t checksum(const Checkpoint& c);

/// Writes F atomically (F.tmp, then rename).
void write_checkpoint(const std::string& path, const Checkpoint& c);
/// Reads F; errors name the file and what is wrong (cannot be read: truncated or corrupt;
/// checksum mismatch: altered) and end with advice. Nothing of the checkpoint is checked
/// against a run here.
Checkpoint read_checkpoint(const std::string& path, const std::string& advice =
                                                        "remove it and its .seg files to start "
                                                        "afresh");
/// Step count of the checkpoint at path without reading the rest, or -1 while there is none
/// that can be read (not written yet, or being replaced): for a watcher of a running job.
long checkpoint_steps(const std::string& path);
/// Checksum of the snapshots held by a sealed segment (what SegmentWriter::checksum() gave).
uint64_t segment_checksum(const std::string& seg_path, size_t n);
/// Name of segment k of checkpoint F.
std::string segment_path(const std::string& ckpt, long k);

/// Writes snapshots into one segment file (tmp path while open; seal() renames it).
class SegmentWriter {
 public:
  SegmentWriter(const std::string& final_path, size_t n);
  ~SegmentWriter();
  /// Appends the engine's current state and the contacts of its last evaluation.
  void snapshot(const Engine& e);
  /// Closes and renames onto the final path.
  void seal();
  long snapshots() const { return nsnap_; }
  /// Checksum of the snapshots appended so far.
  uint64_t checksum() const { return sum_; }

 private:
  void contacts(const ContactSpans& c);  // a snapshot's contacts and offset; ends it
  std::string final_, tmp_;
  uint64_t sum_;
  size_t n_;
  h5::File* f_ = nullptr;
  long nsnap_ = 0;
  uint64_t ncont_ = 0;
  std::vector<uint64_t> offsets_{0};
};

/// Appends every snapshot of a sealed segment to the writer, in order.
long append_segment(SampleWriter& w, const std::string& seg_path, size_t n);

}  // namespace vc::sim
