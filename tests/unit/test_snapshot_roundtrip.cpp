// Snapshot output: what SnapshotWriter stores reads back bit for bit, the XDMF index points at datasets that
// exist with the shapes it claims, and make_snapshot turns Particles/Bonds into the documented layout.
#include <gtest/gtest.h>
#include <hdf5.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <string>
#include <tuple>
#include <utility>
#include <variant>
#include <vector>

#include "io/snapshot_writer.hpp"

namespace numfrac {
namespace {

// The writer opens without HDF5's file lock; a second open in the same process must use the same setting.
hid_t unlocked_access() {
  static const hid_t access = [] {
    const hid_t a = H5Pcreate(H5P_FILE_ACCESS);
    H5Pset_file_locking(a, false, true);
    return a;
  }();
  return access;
}

namespace fs = std::filesystem;

// A fresh directory per test, removed afterwards.
class TempDir {
 public:
  TempDir() {
    std::string pattern = (fs::temp_directory_path() / "numfrac_snapshot_XXXXXX").string();
    if (mkdtemp(pattern.data()) == nullptr) throw std::runtime_error("mkdtemp failed");
    path_ = pattern;
  }
  ~TempDir() {
    std::error_code ignored;
    fs::remove_all(path_, ignored);
  }
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;

  const fs::path& path() const { return path_; }
  std::string str() const { return path_.string(); }
  std::string h5() const { return (path_ / "snapshots.h5").string(); }
  std::string xdmf() const { return (path_ / "snapshots.xdmf").string(); }

 private:
  fs::path path_;
};

// Values that are not round in binary (0.1 steps, negatives, tiny and huge magnitudes), so exact equality
// after the round trip means no conversion happened on the way.
SnapshotData synthetic(int dimension, std::size_t n, std::int64_t step, double time, std::vector<std::int64_t> bonds) {
  SnapshotData s;
  s.step = step;
  s.time = time;
  s.dimension = dimension;
  for (std::size_t k = 0; k < n; ++k) {
    const double x = 0.1 * static_cast<double>(k) + 1e-3 * static_cast<double>(step);
    s.global_id().push_back(1000 + 7 * static_cast<std::int64_t>(k));
    const double z = dimension == 3 ? -x / 3.0 : 0.0;
    s.position().insert(s.position().end(), {x, 2.0 * x + 1e-17, z});
    s.real("velocity").insert(s.real("velocity").end(), {-x * 1e-9, 1e300 * x, dimension == 3 ? 0.7 : 0.0});
    s.real("displacement").insert(s.real("displacement").end(), {x / 7.0, -x / 11.0, dimension == 3 ? x / 13.0 : 0.0});
    if (dimension == 2) {
      s.real("orientation").push_back(0.3 * static_cast<double>(k) - 1.0);
    } else {
      s.real("orientation").insert(s.real("orientation").end(), {0.5, -0.5, 0.5, 0.1 * static_cast<double>(k)});
    }
    s.int32("broken_bonds").push_back(static_cast<std::int32_t>(k % 3));
    s.real("mass").push_back(1.0 + 0.5 * double(k));
  }
  s.bonds = std::move(bonds);
  return s;
}

// Every column of snapshot_columns(), by name, and the rest of the snapshot.
void expect_same(const SnapshotData& expected, const SnapshotData& actual) {
  EXPECT_EQ(expected.step, actual.step);
  EXPECT_EQ(expected.time, actual.time);
  EXPECT_EQ(expected.dimension, actual.dimension);
  EXPECT_EQ(expected.omitted, actual.omitted);
  for (const SnapshotColumn& c : snapshot_columns())
    EXPECT_TRUE(expected.values(c.name) == actual.values(c.name)) << "column " << c.name;
  EXPECT_EQ(expected.bonds, actual.bonds);
}

std::string read_text(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream text;
  text << in.rdbuf();
  return text.str();
}

// Tag nesting and attribute quoting: enough to catch a truncated or mis-assembled file without an XML library.
bool well_formed(const std::string& xml, std::string& error) {
  std::vector<std::string> open;
  int roots = 0;
  std::size_t at = 0;
  while ((at = xml.find('<', at)) != std::string::npos) {
    if (xml.compare(at, 2, "<?") == 0 || xml.compare(at, 2, "<!") == 0) {
      at = xml.find('>', at);
      if (at == std::string::npos) return error = "unterminated declaration", false;
      continue;
    }
    const std::size_t end = xml.find('>', at);
    if (end == std::string::npos) return error = "unterminated tag", false;
    const std::string tag = xml.substr(at + 1, end - at - 1);
    at = end + 1;
    if (std::count(tag.begin(), tag.end(), '"') % 2 != 0) return error = "unbalanced quotes in <" + tag + ">", false;
    if (tag.starts_with("/")) {
      if (open.empty() || open.back() != tag.substr(1)) return error = "unexpected </" + tag.substr(1) + ">", false;
      open.pop_back();
      continue;
    }
    const std::string name = tag.substr(0, tag.find_first_of(" \t\n/"));
    if (open.empty()) ++roots;
    if (!tag.ends_with("/")) open.push_back(name);
  }
  if (!open.empty()) return error = "unclosed <" + open.back() + ">", false;
  if (roots != 1) return error = std::to_string(roots) + " root elements", false;
  return true;
}

// The value of attribute `name` in the tag starting at `tag_start`, or "" when the tag has none.
std::string tag_attribute(const std::string& xml, std::size_t tag_start, const std::string& name) {
  const std::size_t tag_end = xml.find('>', tag_start);
  const std::size_t at = xml.find(" " + name + "=\"", tag_start);
  if (at == std::string::npos || at > tag_end) return "";
  const std::size_t value = at + name.size() + 3;
  return xml.substr(value, xml.find('"', value) - value);
}

struct XdmfSnapshot {
  std::string group;
  double time = 0.0;
  std::string body;  // the text of its Spatial collection, up to the next one
};

std::vector<XdmfSnapshot> xdmf_snapshots(const std::string& xml) {
  std::vector<XdmfSnapshot> found;
  const std::string spatial = "CollectionType=\"Spatial\"";
  for (std::size_t at = xml.find(spatial); at != std::string::npos;) {
    const std::size_t tag_start = xml.rfind('<', at);
    const std::size_t next = xml.find(spatial, at + spatial.size());
    XdmfSnapshot s;
    s.group = tag_attribute(xml, tag_start, "Name");
    s.body = xml.substr(tag_start, next == std::string::npos ? std::string::npos : next - tag_start);
    const std::size_t time_tag = s.body.find("<Time ");
    // The Time must be the collection's first child, before any of its grids.
    if (time_tag != std::string::npos && time_tag < s.body.find("<Grid ", 1))
      s.time = std::strtod(tag_attribute(s.body, time_tag, "Value").c_str(), nullptr);
    else s.time = -1.0;
    found.push_back(s);
    at = next;
  }
  return found;
}

// Every "snapshots.h5:/path" DataItem, with the Dimensions it declares.
std::vector<std::pair<std::string, std::vector<hsize_t>>> xdmf_references(const std::string& xml) {
  std::vector<std::pair<std::string, std::vector<hsize_t>>> refs;
  const std::string open = "<DataItem ";
  for (std::size_t at = xml.find(open); at != std::string::npos; at = xml.find(open, at + 1)) {
    const std::size_t text = xml.find('>', at) + 1;
    const std::string reference = xml.substr(text, xml.find('<', text) - text);
    EXPECT_EQ(tag_attribute(xml, at, "Format"), "HDF");
    EXPECT_TRUE(reference.starts_with("snapshots.h5:/")) << reference;
    std::istringstream dims(tag_attribute(xml, at, "Dimensions"));
    std::vector<hsize_t> shape;
    for (hsize_t d; dims >> d;) shape.push_back(d);
    refs.emplace_back(reference.substr(reference.find(':') + 1), shape);
  }
  return refs;
}

// Shape of a dataset (following soft links), or nullopt-like empty + false when it does not open.
bool dataset_shape(const std::string& h5_file, const std::string& path, std::vector<hsize_t>& shape) {
  const hid_t file = H5Fopen(h5_file.c_str(), H5F_ACC_RDONLY, unlocked_access());
  if (file < 0) return false;
  const hid_t dataset = H5Dopen2(file, path.c_str(), H5P_DEFAULT);
  bool ok = dataset >= 0;
  if (ok) {
    const hid_t space = H5Dget_space(dataset);
    const int rank = H5Sget_simple_extent_ndims(space);
    shape.assign(static_cast<std::size_t>(rank > 0 ? rank : 0), 0);
    ok = rank > 0 && H5Sget_simple_extent_dims(space, shape.data(), nullptr) == rank;
    H5Sclose(space);
    H5Dclose(dataset);
  }
  H5Fclose(file);
  return ok;
}

H5L_type_t link_type(const std::string& h5_file, const std::string& path) {
  const hid_t file = H5Fopen(h5_file.c_str(), H5F_ACC_RDONLY, unlocked_access());
  H5L_info_t info{};
  info.type = H5L_TYPE_ERROR;
  if (file >= 0) {
    if (H5Lget_info(file, path.c_str(), &info, H5P_DEFAULT) < 0) info.type = H5L_TYPE_ERROR;
    H5Fclose(file);
  }
  return info.type;
}

void expect_xdmf_consistent(const TempDir& dir, const std::vector<SnapshotData>& written) {
  ASSERT_TRUE(fs::exists(dir.xdmf()));
  EXPECT_FALSE(fs::exists(dir.xdmf() + ".tmp"));
  const std::string xml = read_text(dir.xdmf());
  std::string error;
  EXPECT_TRUE(well_formed(xml, error)) << error;
  EXPECT_NE(xml.find(R"(CollectionType="Temporal")"), std::string::npos);

  const std::vector<XdmfSnapshot> grids = xdmf_snapshots(xml);
  ASSERT_EQ(grids.size(), written.size());
  for (std::size_t k = 0; k < grids.size(); ++k) {
    char name[32];
    std::snprintf(name, sizeof name, "snapshot_%06zu", k);
    EXPECT_EQ(grids[k].group, name);
    EXPECT_EQ(grids[k].time, written[k].time) << "time of " << name;
    const bool has_bonds = !written[k].bonds.empty();
    EXPECT_EQ(grids[k].body.find(R"(<Grid Name="bonds")") != std::string::npos, has_bonds) << name;
    EXPECT_NE(grids[k].body.find(R"(<Grid Name="particles")"), std::string::npos) << name;
    EXPECT_NE(grids[k].body.find("NumberOfElements=\"" + std::to_string(written[k].global_id().size()) + "\""),
              std::string::npos)
        << name;
  }

  const auto refs = xdmf_references(xml);
  EXPECT_FALSE(refs.empty());
  for (const auto& [path, declared] : refs) {
    std::vector<hsize_t> actual;
    EXPECT_TRUE(dataset_shape(dir.h5(), path, actual)) << path << " is not a dataset in snapshots.h5";
    EXPECT_EQ(actual, declared) << "Dimensions of " << path;
  }
}

TEST(SnapshotRoundTrip, ThreeDimensionalSnapshotsReadBackExactly) {
  TempDir dir;
  const std::vector<std::int64_t> bonds{0, 1, 1, 2, 2, 3, 0, 4};
  const std::vector<SnapshotData> written{
      synthetic(3, 5, 0, 0.0, bonds), synthetic(3, 5, 1500, 1.5e-4, bonds),  // unchanged connectivity: shared
      synthetic(3, 5, 3000, 1e-3 / 3.0, {0, 1, 2, 3}),                       // bonds broke: written anew
  };
  {
    SnapshotWriter writer(dir.str());
    for (std::size_t k = 0; k < written.size(); ++k) {
      writer.write(written[k]);
      EXPECT_EQ(writer.count(), k + 1);
      // The index is complete after every snapshot, not only at the end of the run.
      expect_xdmf_consistent(dir, std::vector<SnapshotData>(written.begin(), written.begin() + k + 1));
    }
    writer.close();
  }

  ASSERT_EQ(snapshot_count(dir.h5()), written.size());
  for (std::size_t k = 0; k < written.size(); ++k) {
    SCOPED_TRACE("snapshot " + std::to_string(k));
    expect_same(written[k], read_snapshot(dir.h5(), k));
  }

  EXPECT_EQ(link_type(dir.h5(), "/snapshot_000000/bonds"), H5L_TYPE_HARD);
  EXPECT_EQ(link_type(dir.h5(), "/snapshot_000001/bonds"), H5L_TYPE_SOFT);
  EXPECT_EQ(link_type(dir.h5(), "/snapshot_000002/bonds"), H5L_TYPE_HARD);
  const std::string xml = read_text(dir.xdmf());
  const auto grids = xdmf_snapshots(xml);
  ASSERT_EQ(grids.size(), 3u);
  EXPECT_NE(grids[1].body.find("snapshots.h5:/snapshot_000000/bonds"), std::string::npos);
  EXPECT_NE(grids[2].body.find("snapshots.h5:/snapshot_000002/bonds"), std::string::npos);
  EXPECT_NE(grids[0].body.find(R"(AttributeType="Matrix")"), std::string::npos);  // quaternion, N x 4
}

TEST(SnapshotRoundTrip, TwoDimensionalSnapshotsWithoutBonds) {
  TempDir dir;
  const std::vector<SnapshotData> written{
      synthetic(2, 4, 10, 0.25, {0, 1, 2, 3}),
      synthetic(2, 4, 20, 0.5, {}),  // everything broke
      synthetic(2, 4, 30, 0.75, {}),
  };
  {
    SnapshotWriter writer(dir.str());
    for (const SnapshotData& s : written) writer.write(s);
    EXPECT_EQ(writer.count(), 3u);
  }  // destructor closes

  ASSERT_EQ(snapshot_count(dir.h5()), 3u);
  for (std::size_t k = 0; k < written.size(); ++k) {
    SCOPED_TRACE("snapshot " + std::to_string(k));
    expect_same(written[k], read_snapshot(dir.h5(), k));
  }
  expect_xdmf_consistent(dir, written);
  const std::string xml = read_text(dir.xdmf());
  const auto grids = xdmf_snapshots(xml);
  ASSERT_EQ(grids.size(), 3u);
  EXPECT_EQ(grids[1].body.find("Polyline"), std::string::npos);
  EXPECT_NE(grids[0].body.find(R"(<Attribute Name="orientation" AttributeType="Scalar")"), std::string::npos);
}

TEST(SnapshotRoundTrip, EmptySnapshot) {
  TempDir dir;
  const SnapshotData empty = synthetic(3, 0, 0, 0.0, {});
  {
    SnapshotWriter writer(dir.str());
    writer.write(empty);
  }
  ASSERT_EQ(snapshot_count(dir.h5()), 1u);
  expect_same(empty, read_snapshot(dir.h5(), 0));
  std::string error;
  EXPECT_TRUE(well_formed(read_text(dir.xdmf()), error)) << error;
  EXPECT_EQ(xdmf_snapshots(read_text(dir.xdmf())).size(), 1u);
}

TEST(SnapshotWriterBehaviour, NewWriterTruncatesThePreviousRun) {
  TempDir dir;
  {
    SnapshotWriter writer(dir.str());
    writer.write(synthetic(3, 2, 0, 0.0, {0, 1}));
    writer.write(synthetic(3, 2, 1, 0.1, {0, 1}));
  }
  SnapshotWriter writer(dir.str());
  EXPECT_EQ(snapshot_count(dir.h5()), 0u);
  EXPECT_FALSE(fs::exists(dir.xdmf())) << "stale XDMF would point into the truncated file";
  writer.write(synthetic(3, 2, 5, 0.5, {0, 1}));
  EXPECT_EQ(snapshot_count(dir.h5()), 1u);
  EXPECT_EQ(read_snapshot(dir.h5(), 0).step, 5);
}

TEST(SnapshotWriterBehaviour, CreatesTheDirectory) {
  TempDir dir;
  const fs::path nested = dir.path() / "run" / "output";
  SnapshotWriter writer(nested.string());
  writer.write(synthetic(2, 1, 0, 0.0, {}));
  EXPECT_TRUE(fs::exists(nested / "snapshots.xdmf"));
}

TEST(SnapshotWriterBehaviour, UnwritableDirectoryThrowsNamingIt) {
  TempDir dir;
  const fs::path blocker = dir.path() / "not_a_directory";
  std::ofstream(blocker) << "x";
  const std::string target = (blocker / "out").string();
  try {
    SnapshotWriter writer(target);
    FAIL() << "expected std::runtime_error";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find(target), std::string::npos) << e.what();
  }
}

TEST(SnapshotWriterBehaviour, CloseIsIdempotentAndWriteAfterCloseThrows) {
  TempDir dir;
  SnapshotWriter writer(dir.str());
  writer.write(synthetic(3, 2, 0, 0.0, {0, 1}));
  writer.close();
  EXPECT_NO_THROW(writer.close());
  EXPECT_THROW(writer.write(synthetic(3, 2, 1, 0.1, {0, 1})), std::runtime_error);
  EXPECT_EQ(writer.count(), 1u);
  EXPECT_EQ(snapshot_count(dir.h5()), 1u);
}

TEST(SnapshotWriterBehaviour, MalformedSnapshotIsRejectedAndTheWriterCarriesOn) {
  TempDir dir;
  SnapshotWriter writer(dir.str());
  SnapshotData bad = synthetic(3, 3, 0, 0.0, {0, 1});
  bad.real("velocity").pop_back();
  EXPECT_THROW(writer.write(bad), std::invalid_argument);
  SnapshotData bad_bond = synthetic(3, 3, 0, 0.0, {0, 3});
  EXPECT_THROW(writer.write(bad_bond), std::invalid_argument);
  SnapshotData bad_dimension = synthetic(2, 3, 0, 0.0, {});
  bad_dimension.dimension = 4;
  EXPECT_THROW(writer.write(bad_dimension), std::invalid_argument);

  const SnapshotData good = synthetic(3, 3, 7, 0.7, {0, 1});
  writer.write(good);
  EXPECT_EQ(writer.count(), 1u);
  writer.close();
  expect_same(good, read_snapshot(dir.h5(), 0));
  expect_xdmf_consistent(dir, {good});
}

TEST(SnapshotWriterBehaviour, FailedXdmfRewriteKeepsThePreviousIndex) {
  TempDir dir;
  SnapshotWriter writer(dir.str());
  const std::vector<SnapshotData> written{synthetic(3, 2, 0, 0.0, {0, 1}), synthetic(3, 2, 1, 0.1, {0, 1}),
                                          synthetic(3, 2, 2, 0.2, {})};
  writer.write(written[0]);
  const std::string before = read_text(dir.xdmf());

  // A directory where the temporary file must go makes the rewrite fail.
  const fs::path temp = dir.xdmf() + ".tmp";
  fs::create_directory(temp);
  try {
    writer.write(written[1]);
    FAIL() << "expected std::runtime_error";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("snapshots.xdmf"), std::string::npos) << e.what();
  }
  EXPECT_EQ(read_text(dir.xdmf()), before);
  EXPECT_EQ(snapshot_count(dir.h5()), 2u);  // the HDF5 part was written and flushed

  fs::remove(temp);
  writer.write(written[2]);
  EXPECT_EQ(writer.count(), 3u);
  expect_xdmf_consistent(dir, written);
}

TEST(ReadSnapshotErrors, MissingFileThrowsNamingIt) {
  TempDir dir;
  const std::string missing = (dir.path() / "nothing.h5").string();
  try {
    read_snapshot(missing, 0);
    FAIL() << "expected std::runtime_error";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find(missing), std::string::npos) << e.what();
  }
  EXPECT_THROW(snapshot_count(missing), std::runtime_error);
}

TEST(ReadSnapshotErrors, CorruptFileThrowsNamingIt) {
  TempDir dir;
  const std::string garbage = (dir.path() / "garbage.h5").string();
  std::ofstream(garbage) << "this is not HDF5\n";
  try {
    snapshot_count(garbage);
    FAIL() << "expected std::runtime_error";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find(garbage), std::string::npos) << e.what();
  }

  // A real snapshot file cut short.
  {
    SnapshotWriter writer(dir.str());
    writer.write(synthetic(3, 50, 0, 0.0, {0, 1}));
  }
  const std::string truncated = (dir.path() / "truncated.h5").string();
  fs::copy_file(dir.h5(), truncated);
  fs::resize_file(truncated, fs::file_size(truncated) / 2);
  EXPECT_THROW(read_snapshot(truncated, 0), std::runtime_error);
}

TEST(ReadSnapshotErrors, ForeignHdf5FileIsRejected) {
  TempDir dir;
  const std::string foreign = (dir.path() / "foreign.h5").string();
  const hid_t file = H5Fcreate(foreign.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT);
  ASSERT_GE(file, 0);
  H5Fclose(file);
  try {
    read_snapshot(foreign, 0);
    FAIL() << "expected std::runtime_error";
  } catch (const std::runtime_error& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find(foreign), std::string::npos) << what;
    EXPECT_NE(what.find("not a numfrac snapshot file"), std::string::npos) << what;
  }
}

TEST(ReadSnapshotErrors, IndexOutOfRangeThrows) {
  TempDir dir;
  const SnapshotData only = synthetic(2, 2, 0, 0.0, {});
  {
    SnapshotWriter writer(dir.str());
    writer.write(only);
  }
  expect_same(only, read_snapshot(dir.h5(), 0));  // the last index there is reads back
  EXPECT_THROW(read_snapshot(dir.h5(), 1), std::runtime_error);
}

template <int D>
struct SampleBody {
  Particles<D> particles;
  Bonds<D> bonds;
};

// Three owned particles and one ghost, ids 100 to 103, particle k in the state set(particles, k, 0.1 (k + 1));
// bonds: 0-1 alive, 1-2 broken, 0-2 alive, 2-ghost alive, 1-ghost broken.
template <int D, class Set>
SampleBody<D> sample_body(Set&& set) {
  SampleBody<D> body;
  Particles<D>& p = body.particles;
  p.resize(4);
  p.n_owned = 3;
  p.n_ghost = 1;
  for (std::size_t k = 0; k < 4; ++k) {
    set(p, k, 0.1 * static_cast<double>(k + 1));
    p.global_id[k] = 100 + static_cast<std::int64_t>(k);
  }
  Bonds<D>& b = body.bonds;
  const BondFrame<D> frame{};
  b.add(0, 1, 0, 1.0, frame);
  b.add(1, 2, 0, 1.0, frame);
  b.add(0, 2, 0, 1.0, frame);
  b.add(2, 3, 0, 1.0, frame);
  b.add(1, 3, 0, 1.0, frame);
  b.alive[1] = 0;
  b.alive[4] = 0;
  return body;
}

// What make_snapshot keeps of the three owned particles of sample_body's layout (ids 100 to 102) and their
// bonds: positions, velocities and displacements as x, y, z rows (z = 0 in 2D), broken-bond counts, live bonds.
template <int D>
void expect_owned_particles_and_live_bonds(const SnapshotData& s, const Particles<D>& p) {
  EXPECT_EQ(s.global_id(), (std::vector<std::int64_t>{100, 101, 102}));
  ASSERT_EQ(s.position().size(), 9u);
  for (std::size_t k = 0; k < 3; ++k) {
    for (std::size_t c = 0; c < D; ++c) {
      EXPECT_EQ(s.position()[3 * k + c], p.position[k][c]);
      EXPECT_EQ(s.real("velocity")[3 * k + c], p.velocity[k][c]);
      EXPECT_EQ(s.real("displacement")[3 * k + c], p.position[k][c] - p.initial_position[k][c]);
    }
    for (std::size_t c = D; c < 3; ++c) {
      EXPECT_EQ(s.position()[3 * k + c], 0.0);
      EXPECT_EQ(s.real("velocity")[3 * k + c], 0.0);
      EXPECT_EQ(s.real("displacement")[3 * k + c], 0.0);
    }
  }
  EXPECT_EQ(s.int32("broken_bonds"), (std::vector<std::int32_t>{0, 2, 1}));
  EXPECT_EQ(s.bonds, (std::vector<std::int64_t>{0, 1, 0, 2}));
}

TEST(MakeSnapshot, ThreeDimensional) {
  const SampleBody<3> body = sample_body<3>([](Particles<3>& p, std::size_t k, double a) {
    p.position[k] = Vec3{{a, -2.0 * a, 3.0 * a}};
    p.initial_position[k] = Vec3{{a / 3.0, 0.7, -a}};
    p.velocity[k] = Vec3{{-a, a * a, 1e-12}};
    p.orientation[k] = Quat{0.9, 0.1 * a, -0.2 * a, 0.3 * a};
  });
  const Particles<3>& p = body.particles;

  const SnapshotData s = make_snapshot(p, body.bonds, 42, 4.2e-3);
  EXPECT_EQ(s.step, 42);
  EXPECT_EQ(s.time, 4.2e-3);
  EXPECT_EQ(s.dimension, 3);
  ASSERT_EQ(s.real("orientation").size(), 12u);
  expect_owned_particles_and_live_bonds(s, p);
  for (std::size_t k = 0; k < 3; ++k) {
    EXPECT_EQ(s.real("orientation")[4 * k + 0], p.orientation[k].w);
    EXPECT_EQ(s.real("orientation")[4 * k + 1], p.orientation[k].x);
    EXPECT_EQ(s.real("orientation")[4 * k + 2], p.orientation[k].y);
    EXPECT_EQ(s.real("orientation")[4 * k + 3], p.orientation[k].z);
  }
}

TEST(MakeSnapshot, TwoDimensionalAndWritable) {
  const SampleBody<2> body = sample_body<2>([](Particles<2>& p, std::size_t k, double a) {
    p.position[k] = Vec2{{a, -a / 3.0}};
    p.initial_position[k] = Vec2{{0.05, a * a}};
    p.velocity[k] = Vec2{{1.0 / a, -a}};
    p.orientation[k] = 0.25 * a - 0.1;
  });
  const Particles<2>& p = body.particles;

  const SnapshotData s = make_snapshot(p, body.bonds, 7, 0.5);
  EXPECT_EQ(s.dimension, 2);
  ASSERT_EQ(s.real("orientation").size(), 3u);
  expect_owned_particles_and_live_bonds(s, p);
  for (std::size_t k = 0; k < 3; ++k) EXPECT_EQ(s.real("orientation")[k], p.orientation[k]);

  TempDir dir;
  {
    SnapshotWriter writer(dir.str());
    writer.write(s);
  }
  expect_same(s, read_snapshot(dir.h5(), 0));
}

// The snapshot columns are the particle fields marked written and the derived fields, nothing else, each once;
// global_id first, the written fields in declaration order, each derived field right after the column its
// declaration names.
template <int D>
void expect_columns_from_declarations() {
  std::vector<std::string> expected;
  Particles<D>::List::for_each([&](const auto& field) {
    if (field.use & kFieldWritten) expected.emplace_back(field.name);
  });
  const auto id = std::find(expected.begin(), expected.end(), "global_id");
  ASSERT_NE(id, expected.end());
  std::rotate(expected.begin(), id, id + 1);
  std::apply(
      [&](const auto&... quantity) {
        const auto place = [&](const auto& q) {
          const auto after = std::find(expected.begin(), expected.end(), q.after);
          ASSERT_NE(after, expected.end()) << q.name << " follows " << q.after;
          expected.insert(after + 1, q.name);
        };
        (place(quantity), ...);
      },
      derived_fields<D>());
  std::vector<std::string> names;
  for (const SnapshotColumn& c : snapshot_columns())
    if (!c.supplied) names.push_back(c.name);
  EXPECT_EQ(names, expected) << D << "D";
}

TEST(SnapshotColumns, AreTheWrittenAndDerivedFieldsOfTheDeclarations) {
  expect_columns_from_declarations<2>();
  expect_columns_from_declarations<3>();
  // The file's schema as the fields declare it today: name, element type, values per row in 2D and 3D (0: a
  // one-dimensional dataset), always present.
  struct Expected {
    const char* name;
    ColumnType type;
    std::size_t width_2d, width_3d;
    bool required;
    bool supplied = false;
  };
  const std::vector<Expected> schema{
      {"global_id", ColumnType::int64, 0, 0, true},   {"position", ColumnType::real, 3, 3, true},
      {"velocity", ColumnType::real, 3, 3, false},    {"displacement", ColumnType::real, 3, 3, false},
      {"orientation", ColumnType::real, 0, 4, false}, {"broken_bonds", ColumnType::int32, 0, 0, false},
      {"mass", ColumnType::real, 0, 0, false},        {"calving_label", ColumnType::int64, 0, 0, false, true},
  };
  const std::vector<SnapshotColumn>& columns = snapshot_columns();
  ASSERT_EQ(columns.size(), schema.size());
  for (std::size_t k = 0; k < schema.size(); ++k) {
    EXPECT_EQ(columns[k].name, schema[k].name);
    EXPECT_EQ(columns[k].type, schema[k].type) << schema[k].name;
    EXPECT_EQ(columns[k].width_2d, schema[k].width_2d) << schema[k].name;
    EXPECT_EQ(columns[k].width_3d, schema[k].width_3d) << schema[k].name;
    EXPECT_EQ(columns[k].required, schema[k].required) << schema[k].name;
    EXPECT_EQ(columns[k].supplied, schema[k].supplied) << schema[k].name;
  }
  std::vector<std::string> selectable;
  for (const SnapshotColumn& c : columns) selectable.push_back(c.name);
  selectable.emplace_back("bonds");
  EXPECT_EQ(snapshot_field_names(), selectable);
}

TEST(SnapshotColumns, AreLookedUpByNameAndType) {
  SnapshotData s;
  s.real("mass").push_back(2.5);
  EXPECT_EQ(s.real("mass"), std::vector<double>{2.5});
  const SnapshotData& view = s;
  EXPECT_TRUE(view.real("velocity").empty());  // not given: empty, as a column not held
  EXPECT_THROW(s.int64("mass"), std::logic_error);
  EXPECT_THROW(view.int32("position"), std::logic_error);
  EXPECT_THROW(s.real("no_such_column"), std::logic_error);
  EXPECT_THROW(snapshot_column("no_such_column"), std::logic_error);
}

// make_snapshot fills every column from the declarations; the file holds every one (the XDMF lists all but the
// geometry, global_id last) and reads back by name.
template <int D>
void expect_every_column_round_trips(const SampleBody<D>& body) {
  // Every column, the run parts' supplied ones too (calving_label: glacier, an iceberg, debris).
  SnapshotSelection every;
  every.supplied.emplace("calving_label", std::vector<std::int64_t>{0, 17, -1});
  const SnapshotData s = make_snapshot(body.particles, body.bonds, 3, 0.25, every);
  EXPECT_EQ(s.int64("calving_label"), (std::vector<std::int64_t>{0, 17, -1}));
  for (const SnapshotColumn& c : snapshot_columns()) {
    const std::size_t size = std::visit([](const auto& v) { return v.size(); }, s.values(c.name));
    EXPECT_EQ(size, 3 * c.values_per_row(D)) << c.name;
  }
  TempDir dir;
  {
    SnapshotWriter writer(dir.str());
    writer.write(s);
  }
  const SnapshotData back = read_snapshot(dir.h5(), 0);
  for (const SnapshotColumn& c : snapshot_columns())
    EXPECT_TRUE(back.values(c.name) == s.values(c.name)) << c.name << " in " << D << "D";
  const std::string xml = read_text(dir.xdmf());
  std::vector<std::string> attributes;
  const std::string open = "<Attribute Name=\"";
  for (std::size_t at = xml.find(open); at != std::string::npos; at = xml.find(open, at + 1))
    attributes.push_back(xml.substr(at + open.size(), xml.find('"', at + open.size()) - at - open.size()));
  EXPECT_EQ(attributes, (std::vector<std::string>{"velocity", "displacement", "orientation", "broken_bonds", "mass",
                                                  "calving_label", "global_id"}));
  // Without the part's values the column is absent from the file and its index (runs without [calving]).
  const SnapshotData plain = make_snapshot(body.particles, body.bonds, 3, 0.25);
  EXPECT_FALSE(plain.holds("calving_label"));
  TempDir other;
  {
    SnapshotWriter writer(other.str());
    writer.write(plain);
  }
  EXPECT_FALSE(read_snapshot(other.h5(), 0).holds("calving_label"));
  EXPECT_EQ(read_text(other.xdmf()).find("calving_label"), std::string::npos);
}

TEST(SnapshotColumns, EveryColumnRoundTripsByName) {
  expect_every_column_round_trips(sample_body<2>([](Particles<2>& p, std::size_t k, double a) {
    p.position[k] = Vec2{{a, 1.0 / a}};
    p.initial_position[k] = Vec2{{a / 7.0, 0.1}};
    p.velocity[k] = Vec2{{-a, 3.0 * a}};
    p.orientation[k] = a - 0.3;
    p.mass[k] = 1e-3 * a;
  }));
  expect_every_column_round_trips(sample_body<3>([](Particles<3>& p, std::size_t k, double a) {
    p.position[k] = Vec3{{a, 1.0 / a, -a}};
    p.initial_position[k] = Vec3{{a / 7.0, 0.1, a / 3.0}};
    p.velocity[k] = Vec3{{-a, 3.0 * a, 1e-9}};
    p.orientation[k] = Quat{0.5, 0.5, -0.5, a};
    p.mass[k] = 1e-3 * a;
  }));
}

}  // namespace
}  // namespace numfrac
