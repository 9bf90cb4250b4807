// Named regression cases of the corpus: inputs that once found a defect, kept as they were
// found (included by corpus.cpp inside main(); m_samples, m_fields, m_closures are the base
// files as models, W the work folder, outs the outputs to check).
//
// 1. scalar-attribute-array (found 2026-12-15 by case fields-fit-6, "attr as doubles /@omega"):
//    a root attribute the readers expect as one number stored as three doubles; h5::File's
//    attr_double read all three into one double: a stack-buffer-overflow (AddressSanitizer).
//    Fixed: attr_double, attr_int and attr_string refuse an attribute of more than one value.
regressions.push_back([&] {
  Model m = m_fields;
  for (auto& a : m.a)
    if (a.obj == "/" && a.name == "omega") { a.kind = 'v'; a.v = {1.0, 2.0, NAN}; }
  save(m, W + "m_reg1.h5");
  return Case{"reg-scalar-attribute-array-fit", "fit", "--fields " + W + "m_reg1.h5 --skip-failed --out " + out + " --tsv " + tsv, outs};
});
regressions.push_back([&] {
  Model m = m_samples;
  for (auto& a : m.a)
    if (a.obj == "/" && a.name == "d_mean") { a.kind = 'v'; a.v = {1e-3, 1e-3}; }
  save(m, W + "m_reg2.h5");
  return Case{"reg-scalar-attribute-array-average", "average", "--in " + W + "m_reg2.h5 --quiet --out " + out, outs};
});
