// Injected write failures for tests (docs/DESIGN.md §10): with VANECELL_FAIL_WRITE=N in the
// environment the N-th write of the HDF5 layer (dataset, rows, strings, attribute, flush or
// close; counted over the process) fails as a full disk would (ENOSPC). Unset: no effect.
#pragma once

namespace vc::fault {

/// True when the current write is the one to fail (counts every call).
bool write_fails();

}  // namespace vc::fault
