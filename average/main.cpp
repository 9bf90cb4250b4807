// average: coarse-grains a particle file (vanecell.samples/1) into a fields file
// (vanecell.fields/2): docs/DESIGN.md §6, paper section 2.3. Thin front end over average.cpp.
#include <CLI/CLI.hpp>

#include "average.hpp"
#include "error.hpp"
#include "output_guard.hpp"

int main(int argc, char** argv) {
  return vc::run_tool("average", [&] {
    vc::average::Params p;
    std::string kernel = "box";
    CLI::App app{"vanecell average: axisymmetric (r, z) coarse graining of a particle file"};
    app.add_option("--in", p.in, "particle file (vanecell.samples/1)")->required();
    app.add_option("--out", p.out, "fields file to write (vanecell.fields/2)")->required();
    app.add_option("--bin", p.bin, "bin size / d_mean (default: scene analysis.bin)");
    app.add_option("--zmin", p.zmin,
                   "Hmin / d_mean: lower bins are not valid (default: scene analysis.zmin)");
    app.add_option(
        "--strain-min", p.strain_min,
        "accumulated strain gamma_dot*window for a valid bin (default: scene analysis.strain_min)");
    app.add_option("--tmin", p.tmin, "first snapshot time used / s");
    app.add_option("--tmax", p.tmax, "last snapshot time used / s");
    app.add_option("--first", p.first, "first snapshot index used")->capture_default_str();
    app.add_option("--last", p.last, "last snapshot index used (-1: last)")->capture_default_str();
    app.add_option("--stride", p.stride, "use every stride-th snapshot of the range")
        ->capture_default_str();
    app.add_option("--kernel", kernel, "box (paper) | gaussian")
        ->check(CLI::IsMember({"box", "gaussian"}))
        ->capture_default_str();
    app.add_option("--width", p.width, "Gaussian standard deviation / bin size")
        ->capture_default_str();
    app.add_option("--min-samples", p.min_samples,
                   "particle centres and velocity pairs per bin (all snapshots) for a valid bin")
        ->capture_default_str();
    app.add_option("--blocks", p.blocks, "blocks of snapshots for the standard errors")
        ->capture_default_str();
    app.add_option("--threads", p.threads, "OpenMP threads (0: all cores)")->capture_default_str();
    app.add_flag("--quiet", p.quiet, "no progress on stderr");
    if (!vc::parse_cli(app, argc, argv)) return 0;
    p.kernel = kernel == "gaussian" ? vc::average::Kernel::gaussian : vc::average::Kernel::box;
    vc::OutputClaim claim{p.out};  // writable and not written by another process, before any work
    const auto fields = vc::average::compute_fields(p);
    vc::average::write_fields(p, fields);
    return 0;
  });
}
