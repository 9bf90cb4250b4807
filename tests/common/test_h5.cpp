// Unit tests of the HDF5 wrapper, provenance and atomic outputs.
#include <unistd.h>
#include <catch2/catch.hpp>
#include <cstdio>
#include <fstream>

#include "atomic.hpp"
#include "h5.hpp"
#include "layout.hpp"
#include "provenance.hpp"

using namespace vc;

static std::string tmpname(const std::string& stem) {
  return "/tmp/vanecell_test_" + std::to_string(getpid()) + "_" + stem;
}

TEST_CASE("h5 round trip of datasets, rows and attributes", "[unit][h5]") {
  const std::string path = tmpname("rt.h5");
  {
    auto f = h5::File::create(path);
    f.write<double>("/a/b/x", {1.0, 2.0, 3.0, 4.0, 5.0, 6.0}, {2, 3});
    f.write<int64_t>("/i", {-3, 7});
    f.write<uint8_t>("/m", {0, 1, 1});
    f.write_strings("/walls/name", {"bottom", "outer", "vane"});
    f.create_dataset<double>("/t/rows", {0, 3}, true, 4);
    std::vector<double> r1{1, 2, 3, 4, 5, 6};
    f.write_rows<double>("/t/rows", 0, 2, r1.data());
    std::vector<double> r2{7, 8, 9};
    f.write_rows<double>("/t/rows", 2, 1, r2.data());
    f.set_attr("/", "pi", 3.25);
    f.set_attr("/", "n", int64_t{42});
    f.set_attr("/a/b/x", "unit", "m");
    f.set_attr("/", "vec", std::vector<double>{1.5, 2.5});
    write_provenance(f, layout::samples::schema, "test", "[run]\nseed = 1\n");
  }
  auto f = h5::File::open(path);
  CHECK(f.shape("/a/b/x") == h5::Shape{2, 3});
  CHECK(f.read<double>("/a/b/x")[5] == 6.0);
  CHECK(f.read<int64_t>("/i")[0] == -3);
  CHECK(f.read<uint8_t>("/m")[2] == 1);
  CHECK(f.read_strings("/walls/name") == std::vector<std::string>{"bottom", "outer", "vane"});
  CHECK(f.shape("/t/rows") == h5::Shape{3, 3});
  CHECK(f.read_rows<double>("/t/rows", 1, 2) == std::vector<double>{4, 5, 6, 7, 8, 9});
  CHECK(f.attr_double("/", "pi") == 3.25);
  CHECK(f.attr_int("/", "n") == 42);
  CHECK(f.attr_string("/a/b/x", "unit") == "m");
  CHECK(f.attr_doubles("/", "vec") == std::vector<double>{1.5, 2.5});
  CHECK(f.exists("/a/b"));
  CHECK_FALSE(f.exists("/a/c/d"));
  CHECK_NOTHROW(require_schema(f, layout::samples::schema));
  CHECK(f.attr_string("/", "writer").rfind("test ", 0) == 0);
  CHECK_THROWS_WITH(require_schema(f, layout::fields::schema),
                    Catch::Contains(path) && Catch::Contains(layout::fields::schema));
  CHECK_THROWS_WITH(f.read<double>("/nope"), Catch::Contains(path) && Catch::Contains("/nope"));
  CHECK_THROWS_WITH(f.read<double>("/a/b/x", {3, 2}), Catch::Contains("shape"));
  CHECK_THROWS_WITH(f.read_rows<double>("/t/rows", 2, 2), Catch::Contains("/t/rows"));
  CHECK_THROWS_WITH(f.attr_double("/", "missing"), Catch::Contains("missing"));
  std::remove(path.c_str());
}

TEST_CASE("h5 rejects missing and corrupt files with their name", "[unit][h5]") {
  CHECK_THROWS_WITH(h5::File::open("/nonexistent/x.h5"), Catch::Contains("/nonexistent/x.h5"));
  const std::string path = tmpname("corrupt.h5");
  {
    std::ofstream o(path);
    o << "this is not hdf5";
  }
  CHECK_THROWS_WITH(h5::File::open(path), Catch::Contains("not an HDF5 file"));
  std::remove(path.c_str());
}

TEST_CASE("atomic output appears only on commit", "[unit][atomic]") {
  const std::string path = tmpname("atomic.h5");
  std::remove(path.c_str());
  {
    AtomicOutput out(path);
    {
      auto f = h5::File::create(out.tmp_path());
      f.write<double>("/x", {1.0});
    }
    CHECK(access(out.tmp_path().c_str(), F_OK) == 0);
    CHECK(access(path.c_str(), F_OK) != 0);
    // not committed: destructor removes the temporary
  }
  CHECK(access((path + ".tmp").c_str(), F_OK) != 0);
  CHECK(access(path.c_str(), F_OK) != 0);
  {
    AtomicOutput out(path);
    {
      auto f = h5::File::create(out.tmp_path());
      f.write<double>("/x", {2.0});
    }
    out.commit();
  }
  CHECK(h5::File::open(path).read<double>("/x")[0] == 2.0);
  std::remove(path.c_str());
}
