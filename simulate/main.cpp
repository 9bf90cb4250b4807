// simulate: thin front end of the DEM engine (docs/DESIGN.md §5). Subcommands:
//   simulate pack --scene S.toml --out pack.h5
//   simulate run  --scene S.toml --init pack.h5|table.tsv --speed V --out samples.h5 [--steps N
//   --sample-every K]
//                 [--checkpoint F [--resume]]
//   simulate scene --scene S.toml --get SECTION.KEY   (one resolved key, for the Makefile)
//   simulate import --scene S.toml --dump 'dump.*.txt' [--contacts 'pairs.*.txt'] --out samples.h5
#include <CLI/CLI.hpp>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <iostream>
#include <type_traits>

#include "error.hpp"
#include "scene.hpp"
#include "signals.hpp"
#include "simulate/parallel/domain.hpp"
#include "simulate/parallel/domain_mpi.hpp"
#include "simulate/run/options.hpp"
#include "simulate/stages/import.hpp"
#include "simulate/stages/plan.hpp"
#include "simulate/stages/stages.hpp"

namespace {

int run(int argc, char** argv);

// A scene value as the Makefile uses it: a list space-separated, a number in its shortest
// round-trip digits, positional from 1e-4 to 1e16 as Python's repr (0.0005, not 5e-04: the
// string names the pipeline's V<speed> folders).
std::string text(double v) {
  char buf[400];
  const double a = std::fabs(v);
  const auto form =
      a == 0 || (a >= 1e-4 && a < 1e16) ? std::chars_format::fixed : std::chars_format::scientific;
  return std::string(buf, std::to_chars(buf, buf + sizeof buf, v, form).ptr);
}
template <class T>
std::string text(const T& v) {
  if constexpr (std::is_same_v<T, std::string>) {
    return v;
  } else if constexpr (std::is_same_v<T, std::vector<double>>) {
    std::string out;
    for (double x : v) out += (out.empty() ? "" : " ") + text(x);
    return out;
  } else {
    return std::to_string(v);
  }
}

// Prints the resolved value of SECTION.KEY; an unknown key is a one-line error.
void print_scene_key(const vc::Scene& scene, const std::string& key) {
  bool found = false;
  vc::visit_scene(scene,
                  [&](const char* section, const char* name, const auto& value, const char*) {
                    if (key == std::string(section) + "." + name) {
                      std::cout << text(value) << "\n";
                      found = true;
                    }
                  });
  if (!found)
    throw vc::Error("scene --get: no scene key '" + key + "' (SECTION.KEY, e.g. pipeline.speeds)");
}

}  // namespace

int main(int argc, char** argv) {
#ifdef VC_MPI
  // under an MPI launcher: one domain per rank (docs/DESIGN.md §5 "Domains"). Rank 0 speaks
  // for the run: the checks and guards run on every rank with the same data, so its errors
  // are every rank's; the other ranks are silent. A failed rank ends every rank.
  vc::sim::MpiRuntime mpi(&argc, &argv);
  if (mpi.size > 1 && mpi.rank != 0 && !std::freopen("/dev/null", "w", stderr)) return 1;
  const int rc = run(argc, argv);
  // The run has ended and said so; what is left is leaving MPI. A rank that exits non-zero
  // first makes mpirun send SIGTERM to the others: that must not print a second line or
  // change their status.
  if (mpi.size > 1) vc::signals::ignore();
  if (mpi.size > 1 && !mpi.finish(rc)) MPI_Abort(MPI_COMM_WORLD, rc);
  return rc;
#else
  if (const int n = vc::sim::launcher_ranks(); n > 1) {
    std::fprintf(stderr,
                 "simulate: error: started as one of %d MPI ranks, but this simulate was built "
                 "without MPI (install libopenmpi-dev and rebuild with make)\n",
                 n);
    return 2;
  }
  return run(argc, argv);
#endif
}

namespace {
int run(int argc, char** argv) {
  return vc::run_tool("simulate", [&] {
    CLI::App app{"vanecell simulate: DEM engine (Hertz-Mindlin, walls, gravity)"};
    app.require_subcommand(1);
    vc::Scene scene;
    vc::sim::RunOptions ro;
    vc::sim::PackOptions po;
    // scene keys belong to the main app (CLI11 reads config files there); subcommands fall
    // through to it, so `simulate run --scene S --material.young 2e8 ...` works
    vc::add_scene_options(app, scene);
    app.fallthrough();

    auto* run = app.add_subcommand("run", "run a scene from an initial state, write samples");
    run->add_option("--init", ro.init,
                    "initial state: particle file (.h5) or table x y z vx vy vz wx wy wz radius")
        ->required();
    run->add_option("--out", ro.out, "particle file to write (HDF5)")->required();
    run->add_option(
        "--steps", ro.steps,
        "time steps to run (default: automatic schedule, spin-up to steady state then sampling)");
    run->add_option("--sample-every", ro.sample_every,
                    "time steps between snapshots (default: automatic, or steps/snapshots)");
    run->add_option("--snapshots", ro.snapshots, "snapshots of the automatic schedule")
        ->capture_default_str();
    run->add_option("--strain", ro.strain,
                    "strain gamma_dot*window next to the vane tip the snapshots must span")
        ->capture_default_str();
    run->add_option("--monitor-every", ro.monitor_every,
                    "time steps between monitor rows (0: min(sample-every, 100))");
    run->add_option("--speed", ro.speed, "dimensionless vane speed V (Eq. 2)");
    run->add_flag("--warm-start", ro.warm_start,
                  "--init is a run of this scene at another speed: start from its state with "
                  "velocities and spins scaled by --speed over its speed");
    run->add_option("--steady-block", ro.steady_block, "steady-state block length / (d/(Omega Ri))")
        ->capture_default_str();
    run->add_option("--steady-agree", ro.steady_agree,
                    "consecutive agreeing block pairs for steady state")
        ->capture_default_str();
    run->add_option("--steady-tol", ro.steady_tol,
                    "relative tolerance of block agreement (besides 2 standard errors)")
        ->capture_default_str();
    run->add_option("--max-spinup-blocks", ro.max_spinup_blocks,
                    "blocks after which sampling starts anyway (warning, steady_reached = 0)")
        ->capture_default_str();
    run->add_option("--spinup-blocks", ro.spinup_blocks,
                    "fixed spin-up of exactly this many blocks (0: until steady; the criterion is "
                    "still recorded)")
        ->capture_default_str();
    run->add_option("--window", ro.window,
                    "fixed sampling window / (d/(Omega Ri)) instead of --strain (0: from --strain)")
        ->capture_default_str();
    run->add_option("--checkpoint", ro.checkpoint,
                    "restart file, written periodically and atomically");
    run->add_flag("--resume", ro.resume,
                  "continue from --checkpoint (starts afresh if it does not exist yet)");
    run->add_option("--checkpoint-every", ro.checkpoint_every,
                    "time steps between checkpoints (0: every --checkpoint-wall seconds)")
        ->capture_default_str();
    run->add_option("--checkpoint-wall", ro.checkpoint_wall,
                    "wall-clock seconds between checkpoints")
        ->capture_default_str();
    run->add_flag("--quiet", ro.quiet, "no progress on stderr");

    auto* pack = app.add_subcommand("pack", "pour and settle a bed (kind box), write one snapshot");
    pack->add_option("--out", po.out, "particle file to write (HDF5)")->required();
    pack->add_option("--max-time", po.max_time, "simulated time limit for settling / s")
        ->capture_default_str();
    pack->add_option("--settle-ke", po.settle_ke, "settled when KE < this * N m g d")
        ->capture_default_str();
    pack->add_flag("--quiet", po.quiet, "no progress on stderr");

    vc::sim::PlanOptions plo;
    auto* plan = app.add_subcommand(
        "plan",
        "the decomposition over MPI ranks without running it: halo and projected efficiency");
    plan->add_option("--ranks", plo.ranks, "rank counts to plan")->capture_default_str();
    plan->add_option("--init", plo.init,
                     "particle file or table (default: the cell filled at --phi)");
    plan->add_option("--phi", plo.phi, "solid fraction of the fill")->capture_default_str();
    plan->add_option("--seed", plo.seed, "seed of the fill")->capture_default_str();
    plan->add_option("--cost", plo.model.c, "model: s per particle-step on one core")
        ->capture_default_str();
    plan->add_option("--ghost-weight", plo.model.ghost_weight,
                     "model: cost of a ghost / cost of a real particle")
        ->capture_default_str();
    plan->add_option("--latency", plo.model.latency, "model: s per message")->capture_default_str();
    plan->add_option("--bandwidth", plo.model.bandwidth, "model: bytes/s per rank")
        ->capture_default_str();

    std::string get_key;
    auto* scene_cmd = app.add_subcommand("scene", "print the resolved scene, or one key of it");
    scene_cmd->add_option(
        "--get", get_key,
        "SECTION.KEY to print (e.g. pipeline.speeds) of a valid scene; default: the whole scene "
        "as TOML");
    vc::sim::ImportOptions io;
    auto* imp = app.add_subcommand(
        "import", "LIGGGHTS / LAMMPS text dumps (optionally gzipped) into a samples file");
    imp->add_option("--dump", io.dump,
                    "particle dumps (dump custom with id x y z vx vy vz omegax omegay omegaz "
                    "radius, any order): a file or a quoted glob 'dump.*.txt'")
        ->required();
    imp->add_option(
        "--contacts", io.contacts,
        "contact dumps (dump local of LIGGGHTS pair/gran/local, or LAMMPS property/local patom1 "
        "patom2 + pair/local fx fy fz), same timesteps; without: kinetic stress only");
    imp->add_option("--contact-columns", io.contact_columns,
                    "the contact dump's columns by name, comma-separated (id1,id2,fx,fy,fz; others "
                    "ignored), or auto")
        ->capture_default_str();
    imp->add_option("--out", io.out, "samples file to write (HDF5)")->required();
    imp->add_option(
           "--speed", io.speed,
           "dimensionless vane speed V (Eq. 2) the dumped run turned the vane at (kind vane)")
        ->capture_default_str();
    imp->add_option(
           "--dt", io.dt,
           "time step of the dumped run / s (0: the scene's); snapshot time = timestep * dt")
        ->capture_default_str();
    imp->add_flag("--quiet", io.quiet, "no summary on stderr (warnings stay)");

    if (!vc::parse_cli(app, argc, argv)) return 0;
    vc::check_keys_of_kind(app, scene);
    const std::string toml = vc::to_toml(scene);
    if (*run) vc::sim::run_stage(scene, toml, ro);
    if (*pack) vc::sim::pack_stage(scene, toml, po);
    if (*plan) vc::sim::plan_stage(scene, plo);
    if (*scene_cmd) {
      if (get_key.empty())
        std::cout << toml;
      else {
        // the Makefile's reader: a scene that could not run is refused before make plans it
        vc::validate(scene);
        print_scene_key(scene, get_key);
      }
    }
    if (*imp) vc::sim::import_stage(scene, toml, io);
    return 0;
  });
}
}  // namespace
