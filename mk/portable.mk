# The portable build (docs/DESIGN.md §13 "The portable build"): the engine compiled for
# x86-64-v2 (SSE4.2, no AVX) into build-portable/ and bin-portable/, so that the scalar twins
# of its AVX2 paths are compiled and tested as well as the paths this machine runs; its
# engine, law and determinism tests run in `make test` (the normal build is untouched; the
# law tests run bin-portable/simulate for their bad-input cases).
PORTABLE_OPT   ?= -O2 -march=x86-64-v2
## PORTABLE_OPT="-O2 -march=x86-64-v2": flags of the portable build (make test-portable)
PORTABLE_TESTS := tests/simulate/test_engine.cpp tests/simulate/test_laws.cpp
$(BIN)/test_engine_portable: $(B)/tests/catch_main.o $(patsubst %.cpp,$(B)/%.o,$(PORTABLE_TESTS)) \
                             $(B)/libsimulate.a $(B)/libcommon.a
	@mkdir -p $(@D)
	$(CXX) $(LDFLAGS) -o $@ $^ $(LDLIBS)
.PHONY: test-portable
## test-portable: the engine built for x86-64-v2 (no AVX2), its engine and law tests
test-portable:
	@if $(CXX) $(PORTABLE_OPT) -dM -E -x c++ /dev/null | grep -q __AVX2__; then \
	  echo "test-portable: PORTABLE_OPT=\"$(PORTABLE_OPT)\" enables AVX2: not the portable build" >&2; exit 1; fi
	@$(MAKE) --no-print-directory B=build-portable BIN=bin-portable OPT="$(PORTABLE_OPT)" \
	  -j$$(nproc) bin-portable/simulate bin-portable/test_engine_portable
	@OMP_WAIT_POLICY=passive bin-portable/test_engine_portable
