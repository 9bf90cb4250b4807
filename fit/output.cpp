#include "output.hpp"

#include <cerrno>
#include <cstring>
#include <fstream>
#include <sstream>

#include "atomic.hpp"
#include "error.hpp"
#include "format.hpp"
#include "h5.hpp"
#include "layout.hpp"
#include "provenance.hpp"

namespace vc::fit {

std::string tsv_text(const std::vector<FitResult>& results) {
  std::ostringstream o;
  o << "# vanecell fit: fit\tparameter\tvalue\tstderr\tn_points (stderr empty where not "
       "applicable; chi2_red = reduced chi-square of the fit)\n";
  for (const FitResult& r : results) {
    if (r.state != "ok") {
      o << "# " << r.state << "\t" << r.fit << r.suffix << "\t" << r.message << "\n";
      continue;
    }
    auto row = [&](const std::string& p, double v, const std::string& se) {
      o << r.fit << "\t" << p << r.suffix << "\t" << fmt("%.10g", v) << "\t" << se << "\t"
        << r.n_points << "\n";
    };
    for (size_t k = 0; k < r.names.size(); ++k) row(r.names[k], r.value[k], fmt("%.10g", r.se[k]));
    for (const Row& d : r.derived)
      row(d.parameter, d.value, d.has_stderr ? fmt("%.10g", d.stderr_) : "");
    if (r.dof > 0) row("chi2_red", r.chi2_red, "");
  }
  return o.str();
}

void write_text_atomic(const std::string& path, const std::string& text) {
  AtomicOutput out(path);
  {
    std::ofstream f(out.tmp_path());
    if (!f) throw Error(path + ": cannot open for writing");
    f << text;
    f.close();
    if (!f) throw Error(path + ": write failed: " + std::strerror(errno));
  }
  out.commit();
}

void write_closures(const std::string& path, const std::vector<FitResult>& results,
                    const std::vector<FieldsData>& fields, const FitOptions& opt) {
  namespace L = vc::layout::closures;
  AtomicOutput out(path);
  {
    h5::File f = h5::File::create(out.tmp_path());
    write_provenance(f, L::schema, "fit", fields.empty() ? "" : fields[0].scene_toml);
    std::vector<std::string> inputs;
    for (const FieldsData& F : fields) inputs.push_back(F.path);
    f.write_strings(L::inputs, inputs);
    std::vector<double> speeds;
    for (const FieldsData& F : fields) speeds.push_back(F.speed);
    f.write(L::speeds, speeds);
    f.set_attr("/", L::attr_closure_set, closures::closure_set_name(opt.cp.set));
    f.set_attr("/", "e", opt.cp.e);
    f.set_attr("/", "mu_p", opt.cp.mu_p);
    f.set_attr("/", "phi_c", opt.cp.phi_c);
    f.set_attr("/", "alpha1", opt.cp.alpha1);
    f.set_attr("/", "DT", opt.DT);
    for (const FitResult& r : results) {
      const std::string& G = r.group;
      if (r.state != "ok") {
        f.write_strings(G + "/message", {r.message});
        f.set_attr(G, L::attr_state, r.state);
        f.set_attr(G, "fit", r.fit);
        f.set_attr(G, "message", r.message);
        continue;
      }
      for (const auto& [name, v] : r.points) f.write(G + "/" + name, v);
      if (r.points.empty()) f.write_strings(G + "/message", {"ok"});
      f.set_attr(G, L::attr_state, std::string("ok"));
      f.set_attr(G, "fit", r.fit);
      std::string names;
      for (size_t k = 0; k < r.names.size(); ++k) names += (k ? "," : "") + r.names[k];
      f.set_attr(G, L::attr_parameters, names);
      f.set_attr(G, L::attr_values, r.value);
      f.set_attr(G, L::attr_stderr, r.se);
      f.set_attr(G, L::attr_covariance, r.cov);  // row-major p x p
      f.set_attr(G, L::attr_n_points, int64_t(r.n_points));
      f.set_attr(G, "dof", int64_t(r.dof));
      if (r.dof > 0) {
        f.set_attr(G, "chi2", r.chi2);
        f.set_attr(G, L::attr_residual, r.chi2_red);
      }
      for (size_t k = 0; k < r.names.size(); ++k) {
        f.set_attr(G, r.names[k], r.value[k]);
        f.set_attr(G, r.names[k] + "_stderr", r.se[k]);
      }
      for (const Row& d : r.derived) {
        f.set_attr(G, d.parameter, d.value);
        if (d.has_stderr) f.set_attr(G, d.parameter + "_stderr", d.stderr_);
      }
      for (const auto& [n, v] : r.attrs) f.set_attr(G, n, v);
      for (const auto& [n, v] : r.text_attrs) f.set_attr(G, n, v);
    }
    f.close();  // a failed write throws before the rename
  }
  out.commit();
}

}  // namespace vc::fit
