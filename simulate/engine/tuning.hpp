// The engine's layout and tuning constants, named in one place. Why each value is what it is,
// with its measurements: docs/DESIGN.md §13 "Tuned constants of the engine".
#pragma once
#include <cstddef>
#include <cstdint>

namespace vc::sim::tuning {

// --- layout -----------------------------------------------------------------------------
// Doubles per row of the force accumulators (Engine::Buffer): fx fy fz - | tx ty tz -, one
// cache line per row.
inline constexpr size_t kAcc = 8;
// The per-row record the pair passes read (Engine::hot_): x y z r | vx vy vz m | wx wy wz -.
// A list entry's partner is then one 32-byte block (touching) or three (pack), instead of
// one cache line in each of up to eleven arrays. Between two steps of one call the records
// are the rows' state (Engine::hot_fresh_).
inline constexpr size_t kHot = 12;

// --- blocking ---------------------------------------------------------------------------
// Rows per tile of the pair passes: a tile's batch stays in cache between its passes.
inline constexpr size_t kTile = 256;
// Inbound entries (pairs whose partner an earlier thread owns) per batch.
inline constexpr size_t kInboundChunk = 4 * kTile;
// Wall list entries per batch of the wall pass.
inline constexpr uint32_t kWallBlock = 256;
// Rows per block of the kicks that read the sums from the particles' arrays.
inline constexpr size_t kKickBlock = 64;
// Contact records made whole at a time for a snapshot's writer (320 kB).
inline constexpr size_t kRecordPiece = 4096;

// --- prefetch distances -----------------------------------------------------------------
// Candidates ahead that the touching pass prefetches a partner's record.
inline constexpr size_t kAhead = 64;
// Candidates ahead that pack() prefetches the candidates' history.
inline constexpr size_t kAheadH = 96;

// --- waiting ----------------------------------------------------------------------------
// Spins of a waiting thread (barrier, a later thread's inbound sums) before it yields its
// core to the others (more threads than cores).
inline constexpr int kSpinsBeforeYield = 4096;
// (a spin-wait's pause: the other hardware thread of the core gets the pipeline)
inline void cpu_relax() {
#if defined(__x86_64__) || defined(__i386__)
  __builtin_ia32_pause();
#endif
}

// --- partition of the rows between threads (Engine::partition_rows) -----------------------
// A row's cost: kRowWeight, kEntryWeight per inbound pair and seam entry, kWallEntryWeight
// per wall entry, kTailWeight more where it waits for a later thread's buffer.
inline constexpr uint64_t kRowWeight = 1;
inline constexpr uint64_t kEntryWeight = 4;
inline constexpr uint64_t kWallEntryWeight = 12;
inline constexpr uint64_t kTailWeight = 4;

// --- memory -----------------------------------------------------------------------------
// Candidates' bytes from which the heap is trimmed after a build of the candidates, and the
// fewest steps since the build before it for a trim: builds closer than that reuse the pages.
inline constexpr size_t kTrimBytes = size_t(2) << 20;
inline constexpr long kTrimGapSteps = 20;

}  // namespace vc::sim::tuning
