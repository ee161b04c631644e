// SPDX-License-Identifier: MIT
// The feature writers: hdf5 (hloc layout, read back with the HDF5 C API and with h5py), npz and
// npy (read back with numpy), COLMAP text; atomic commit, resume and determinism; one writer
// per output (lock), checkpoints that survive a hard stop, temporary files of dead runs
// removed, and resume refusing other settings.
#include "ness/feature_io.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <hdf5.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "ness/error.hpp"

#include "libness/src/io/hdf5_handle.hpp"
#include "tests/test_util.hpp"

namespace ness {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;

ImageFeatures MakeFeatures(const std::string& name, int n, int d, bool stability) {
  std::mt19937 rng(test::TestSeed() + static_cast<uint32_t>(n));
  std::uniform_real_distribution<float> u(0.f, 1.f);
  ImageFeatures f;
  f.name = name;
  f.width = 640;
  f.height = 480;
  for (int i = 0; i < n; ++i) {
    Keypoint k;
    k.x = 640 * u(rng);
    k.y = 480 * u(rng);
    k.score = u(rng);
    k.base_score = u(rng);
    if (stability) k.stability = u(rng);
    f.keypoints.push_back(k);
  }
  f.has_stability = stability;
  if (d > 0) {
    f.descriptors.create(n, d, CV_32F);
    for (int i = 0; i < n; ++i)
      for (int j = 0; j < d; ++j) f.descriptors.at<float>(i, j) = std::floor(256 * u(rng));
    f.descriptor_kind = "sift";
    f.keypoint_scale = 2.5f;
  }
  return f;
}

std::string Run(const std::string& command) {
  std::string out;
  FILE* p = popen(command.c_str(), "r");
  if (!p) return out;
  char buf[4096];
  size_t n;
  while ((n = fread(buf, 1, sizeof(buf), p)) > 0) out.append(buf, n);
  const int status = pclose(p);
  EXPECT_EQ(status, 0) << command << "\n" << out;
  return out;
}

// Reads an output with the Debian python3 + h5py/numpy (independent of our writer).
nlohmann::json PythonDump(const std::string& kind, const fs::path& path) {
  const char* py = std::getenv("NESS_TEST_PYTHON");
  const std::string python = py ? py : "/usr/bin/python3";
  const std::string script = test::SourceDir() + "/tests/extract/dump_features.py";
  const std::string out = Run(python + " " + script + " " + kind + " '" + path.string() + "' 2>&1");
  try {
    return nlohmann::json::parse(out);
  } catch (const std::exception&) {
    ADD_FAILURE() << "python reader failed (needs python3-h5py and python3-numpy, see "
                     "scripts/install_deps.sh):\n"
                  << out;
    return {};
  }
}

void ExpectArraysMatch(const nlohmann::json& g, const ImageFeatures& f) {
  const size_t n = f.keypoints.size();
  ASSERT_TRUE(g.contains("keypoints")) << g.dump().substr(0, 200);
  EXPECT_EQ(g["keypoints"]["dtype"], "<f4");
  EXPECT_EQ(g["keypoints"]["shape"], nlohmann::json({n, 2}));
  EXPECT_EQ(g["scores"]["shape"], nlohmann::json({n}));
  EXPECT_EQ(g["base_scores"]["dtype"], "<f4");
  EXPECT_EQ(g["image_size"]["data"], nlohmann::json({640.0, 480.0}));
  for (size_t i = 0; i < n; ++i) {
    EXPECT_EQ(g["keypoints"]["data"][2 * i].get<float>(), f.keypoints[i].x - 0.5f);
    EXPECT_EQ(g["keypoints"]["data"][2 * i + 1].get<float>(), f.keypoints[i].y - 0.5f);
    EXPECT_EQ(g["scores"]["data"][i].get<float>(), f.keypoints[i].score);
    EXPECT_EQ(g["base_scores"]["data"][i].get<float>(), f.keypoints[i].base_score);
    if (f.has_stability) {
      EXPECT_EQ(g["stability"]["data"][i].get<float>(), f.keypoints[i].stability);
    }
  }
  EXPECT_EQ(g.contains("stability"), f.has_stability);
  if (!f.descriptors.empty()) {
    const int d = f.descriptors.cols;
    EXPECT_EQ(g["descriptors"]["shape"], nlohmann::json({d, static_cast<int>(n)}));
    for (size_t i = 0; i < n; ++i)
      for (int j = 0; j < d; ++j)
        ASSERT_EQ(g["descriptors"]["data"][j * n + i].get<float>(),
                  f.descriptors.at<float>(static_cast<int>(i), j));
  } else {
    EXPECT_FALSE(g.contains("descriptors"));
  }
}

std::vector<float> ReadHdf5Floats(hid_t file, const std::string& path, std::vector<hsize_t>* dims) {
  const io::Hdf5Handle set(H5Dopen2(file, path.c_str(), H5P_DEFAULT));
  EXPECT_TRUE(set.valid()) << path;
  if (!set.valid()) return {};
  const io::Hdf5Handle space(H5Dget_space(set.get()));
  dims->resize(static_cast<size_t>(H5Sget_simple_extent_ndims(space.get())));
  H5Sget_simple_extent_dims(space.get(), dims->data(), nullptr);
  std::vector<float> v(static_cast<size_t>(H5Sget_simple_extent_npoints(space.get())));
  if (!v.empty()) H5Dread(set.get(), H5T_NATIVE_FLOAT, H5S_ALL, H5S_ALL, H5P_DEFAULT, v.data());
  return v;
}

TEST(FeatureIoTest, FormatNamesRoundTrip) {
  for (auto f : {FeatureFormat::kHdf5,
                 FeatureFormat::kColmap,
                 FeatureFormat::kNpz,
                 FeatureFormat::kColmapDb}) {
    EXPECT_EQ(ParseFeatureFormat(ToString(f)), f);
  }
  EXPECT_EQ(ToString(FeatureFormat::kColmapDb), "colmap-db");
  EXPECT_THROW(ParseFeatureFormat("h5"), InvalidArgument);
}

TEST(FeatureIoTest, Hdf5HlocLayoutReadBackWithCApiAndH5py) {
  const fs::path dir = test::ScratchDir();
  const auto a = MakeFeatures("a.jpg", 37, 128, false);
  const auto b = MakeFeatures("seq/night/b.png", 0, 0, true);
  const auto c = MakeFeatures("seq/c.png", 5, 0, true);
  FeatureWriterOptions options;
  options.output = (dir / "out" / "f.h5").string();
  options.attributes["detector"] = "shi-tomasi";
  {
    auto writer = FeatureWriter::Create(options);
    writer->Write(a);
    writer->Write(b);
    writer->Write(c);
    EXPECT_TRUE(writer->Contains("seq/night/b.png"));
    EXPECT_FALSE(fs::exists(options.output)) << "visible before Commit";
    writer->Commit();
  }
  ASSERT_TRUE(fs::exists(options.output));
  EXPECT_EQ(std::distance(fs::directory_iterator(dir / "out"), {}), 1) << "temporary file left";

  {
    const io::Hdf5Handle h5(H5Fopen(options.output.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT));
    ASSERT_TRUE(h5.valid());
    const hid_t file = h5.get();
    std::vector<hsize_t> dims;
    const auto kp = ReadHdf5Floats(file, "/a.jpg/keypoints", &dims);
    EXPECT_EQ(dims, (std::vector<hsize_t>{37, 2}));
    EXPECT_EQ(kp[2 * 36 + 1], a.keypoints[36].y - 0.5f);
    const auto desc = ReadHdf5Floats(file, "/a.jpg/descriptors", &dims);
    EXPECT_EQ(dims, (std::vector<hsize_t>{128, 37}));
    EXPECT_EQ(desc[5 * 37 + 3], a.descriptors.at<float>(3, 5));
    ReadHdf5Floats(file, "/seq/night/b.png/keypoints", &dims);
    EXPECT_EQ(dims, (std::vector<hsize_t>{0, 2}));
    H5O_info_t info;
    ASSERT_GE(H5Oget_info_by_name(file, "/seq/night", &info, H5P_DEFAULT), 0);
    EXPECT_EQ(info.type, H5O_TYPE_GROUP);  // '/' nests groups, as h5py/hloc do
  }

  const auto dump = PythonDump("h5", options.output);
  ASSERT_TRUE(dump.contains("a.jpg")) << dump.dump().substr(0, 300);
  ExpectArraysMatch(dump["a.jpg"], a);
  ExpectArraysMatch(dump["seq/night/b.png"], b);
  ExpectArraysMatch(dump["seq/c.png"], c);
  EXPECT_EQ(dump["__attrs__"]["detector"], "shi-tomasi");
}

TEST(FeatureIoTest, Hdf5WithoutCommitLeavesPreviousFileUntouched) {
  const fs::path dir = test::ScratchDir();
  FeatureWriterOptions options;
  options.output = (dir / "f.h5").string();
  {
    auto writer = FeatureWriter::Create(options);
    writer->Write(MakeFeatures("old.jpg", 3, 0, false));
    writer->Commit();
  }
  const auto before = fs::file_size(options.output);
  {
    auto writer = FeatureWriter::Create(options);
    writer->Write(MakeFeatures("new.jpg", 300, 128, false));
    // destroyed without Commit (an interrupted run)
  }
  EXPECT_EQ(fs::file_size(options.output), before);
  EXPECT_EQ(std::distance(fs::directory_iterator(dir), {}), 1) << "temporary file left";
  const auto dump = PythonDump("h5", options.output);
  EXPECT_TRUE(dump.contains("old.jpg"));
  EXPECT_FALSE(dump.contains("new.jpg"));
}

TEST(FeatureIoTest, Hdf5ResumeKeepsGroupsAndChecksSettings) {
  const fs::path dir = test::ScratchDir();
  FeatureWriterOptions options;
  options.output = (dir / "f.h5").string();
  options.attributes["detector"] = "shi-tomasi";
  {
    auto writer = FeatureWriter::Create(options);
    writer->Write(MakeFeatures("x/1.jpg", 3, 0, false));
    writer->Commit();
  }
  options.resume = true;
  {
    auto writer = FeatureWriter::Create(options);
    EXPECT_TRUE(writer->Contains("x/1.jpg"));
    EXPECT_FALSE(writer->Contains("x"));
    EXPECT_FALSE(writer->Contains("x/2.jpg"));
    writer->Write(MakeFeatures("x/2.jpg", 4, 0, false));
    writer->Commit();
  }
  const auto dump = PythonDump("h5", options.output);
  EXPECT_TRUE(dump.contains("x/1.jpg"));
  EXPECT_TRUE(dump.contains("x/2.jpg"));
  options.attributes["detector"] = "harris";
  try {
    FeatureWriter::Create(options);
    ADD_FAILURE() << "resume with other settings accepted";
  } catch (const InvalidArgument& e) {
    EXPECT_THAT(e.what(), HasSubstr("detector = shi-tomasi"));
  }
  // Without --resume the file is replaced.
  options.resume = false;
  {
    auto writer = FeatureWriter::Create(options);
    EXPECT_FALSE(writer->Contains("x/1.jpg"));
    writer->Write(MakeFeatures("y.jpg", 1, 0, false));
    writer->Commit();
  }
  const auto replaced = PythonDump("h5", options.output);
  EXPECT_FALSE(replaced.contains("x/1.jpg"));
  EXPECT_TRUE(replaced.contains("y.jpg"));
}

TEST(FeatureIoTest, Hdf5ResumeOfANonHdf5FileIsAClearError) {
  const fs::path dir = test::ScratchDir();
  std::ofstream(dir / "f.h5") << "garbage";
  FeatureWriterOptions options;
  options.output = (dir / "f.h5").string();
  options.resume = true;
  try {
    FeatureWriter::Create(options);
    ADD_FAILURE();
  } catch (const IoError& e) {
    EXPECT_THAT(e.what(), HasSubstr("not an HDF5 file"));
  }
}

TEST(FeatureIoTest, Hdf5NestedNamesNeverDeleteEachOther) {
  const fs::path dir = test::ScratchDir();
  FeatureWriterOptions options;
  options.output = (dir / "f.h5").string();
  {
    auto writer = FeatureWriter::Create(options);
    using Pairs = std::vector<std::pair<std::string, std::string>>;
    EXPECT_EQ(writer->NameConflicts({"x.jpg", "x.jpg/y.jpg", "z.jpg"}),
              (Pairs{{"x.jpg/y.jpg", "x.jpg"}}));
    writer->Write(MakeFeatures("x.jpg/y.jpg", 3, 0, false));
    // Writing "x.jpg" would replace the group that holds x.jpg/y.jpg.
    EXPECT_THROW(writer->Write(MakeFeatures("x.jpg", 2, 0, false)), IoError);
    writer->Commit();
  }
  options.resume = true;
  {
    auto writer = FeatureWriter::Create(options);
    using Pairs = std::vector<std::pair<std::string, std::string>>;
    EXPECT_EQ(writer->NameConflicts({"x.jpg"}), (Pairs{{"x.jpg/y.jpg", "x.jpg"}}));
    writer->Write(MakeFeatures("a.jpg", 1, 0, false));
    EXPECT_THROW(writer->Write(MakeFeatures("a.jpg/b.jpg", 1, 0, false)), IoError);
    writer->Commit();
  }
  const auto dump = PythonDump("h5", options.output);
  EXPECT_TRUE(dump.contains("x.jpg/y.jpg"));
  EXPECT_FALSE(dump.contains("x.jpg"));
  EXPECT_TRUE(dump.contains("a.jpg"));
  EXPECT_FALSE(dump.contains("a.jpg/b.jpg"));
}

TEST(FeatureIoTest, OneWriterPerOutput) {
  const fs::path dir = test::ScratchDir();
  for (const auto format : {FeatureFormat::kHdf5, FeatureFormat::kNpz}) {
    FeatureWriterOptions options;
    options.format = format;
    options.output = (dir / (format == FeatureFormat::kHdf5 ? "f.h5" : "npz")).string();
    {
      auto first = FeatureWriter::Create(options);
      EXPECT_TRUE(fs::exists(options.output + ".lock"));
      try {
        FeatureWriter::Create(options);
        ADD_FAILURE() << "a second writer of " << options.output << " was accepted";
      } catch (const IoError& e) {
        EXPECT_THAT(
            e.what(),
            HasSubstr(options.output + " is being written by another process (pid " +
                      std::to_string(::getpid()) + ", lock file " + options.output + ".lock)"));
      }
      first->Write(MakeFeatures("a.jpg", 2, 0, false));
      first->Commit();
    }
    EXPECT_FALSE(fs::exists(options.output + ".lock")) << "lock file left";
    FeatureWriter::Create(options);  // free again
  }
}

TEST(FeatureIoTest, Hdf5CheckpointsSurviveAHardStop) {
  const fs::path dir = test::ScratchDir();
  FeatureWriterOptions options;
  options.output = (dir / "f.h5").string();
  options.attributes = {{"detector", "shi-tomasi"}};
  // A child process writes two images, checkpoints, writes a third and dies without any
  // clean-up, as under SIGKILL.
  const pid_t child = ::fork();
  ASSERT_GE(child, 0);
  if (child == 0) {
    auto writer = FeatureWriter::Create(options);
    writer->Write(MakeFeatures("a.jpg", 3, 0, false));
    writer->Write(MakeFeatures("b.jpg", 4, 0, false));
    writer->Checkpoint();
    writer->Write(MakeFeatures("c.jpg", 5, 0, false));
    ::_exit(0);
  }
  int status = 0;
  ASSERT_EQ(::waitpid(child, &status, 0), child);
  ASSERT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0);
  const auto dump = PythonDump("h5", options.output);
  EXPECT_TRUE(dump.contains("a.jpg"));
  EXPECT_TRUE(dump.contains("b.jpg"));
  EXPECT_FALSE(dump.contains("c.jpg"));
  EXPECT_EQ(dump["__attrs__"]["detector"], "shi-tomasi");
  std::vector<std::string> stale;
  for (const auto& e : fs::directory_iterator(dir)) {
    const std::string name = e.path().filename().string();
    if (name.rfind("f.h5.tmp.", 0) == 0) stale.push_back(e.path().string());
  }
  ASSERT_EQ(stale.size(), 1u) << "the dead run's working file";
  // A working file of a live process (PID 1) is never touched.
  const std::string live = options.output + ".tmp.1.0";
  std::ofstream(live) << "x";
  options.resume = true;
  {
    auto writer = FeatureWriter::Create(options);  // the dead run's lock file does not block
    EXPECT_EQ(writer->stale_files_removed(), stale);
    EXPECT_TRUE(writer->Contains("b.jpg"));
    EXPECT_FALSE(writer->Contains("c.jpg"));
    writer->Write(MakeFeatures("c.jpg", 5, 0, false));
    writer->Checkpoint();
    writer->Write(MakeFeatures("d.jpg", 1, 0, false));
    writer->Commit();
  }
  EXPECT_FALSE(fs::exists(stale[0]));
  EXPECT_TRUE(fs::exists(live));
  const auto done = PythonDump("h5", options.output);
  for (const char* name : {"a.jpg", "b.jpg", "c.jpg", "d.jpg"}) EXPECT_TRUE(done.contains(name));
}

TEST(FeatureIoTest, ResumeRefusesOtherSettings) {
  const fs::path dir = test::ScratchDir();
  FeatureWriterOptions options;
  options.output = (dir / "f.h5").string();
  options.attributes = {
      {"detector", "shi-tomasi"}, {"with_stability", "on"}, {"stability_seed", "0"}};
  {
    auto writer = FeatureWriter::Create(options);
    writer->Write(MakeFeatures("a.jpg", 3, 0, true));
    writer->Commit();
  }
  options.resume = true;
  auto error_of = [&](const FeatureWriterOptions& o) -> std::string {
    try {
      FeatureWriter::Create(o);
    } catch (const InvalidArgument& e) {
      return e.what();
    }
    return "";
  };
  EXPECT_EQ(error_of(options), "");
  // A setting this run does not have at all differs too (the file lists its settings).
  FeatureWriterOptions fewer = options;
  fewer.attributes = {{"detector", "shi-tomasi"}, {"with_stability", "on"}};
  EXPECT_THAT(error_of(fewer),
              HasSubstr("was made with stability_seed = 0, this run has no stability_seed"));
  fewer.attributes["with_stability"] = "off";
  EXPECT_THAT(error_of(fewer), HasSubstr("stability"));
  FeatureWriterOptions more = options;
  more.attributes["model_sha256"] = "abc";
  EXPECT_THAT(error_of(more),
              HasSubstr("was made without model_sha256, this run has model_sha256 = abc"));
  // A file of an older ness extract: no list of settings, and fewer of them.
  const std::string old = (dir / "old.h5").string();
  {
    FeatureWriterOptions o;
    o.output = old;
    o.attributes = {{"detector", "shi-tomasi"}};
    auto writer = FeatureWriter::Create(o);
    writer->Write(MakeFeatures("a.jpg", 3, 0, false));
    writer->Commit();
    const io::Hdf5Handle file(H5Fopen(old.c_str(), H5F_ACC_RDWR, H5P_DEFAULT));
    ASSERT_TRUE(file.valid());
    H5Adelete(file.get(), "ness_settings");
  }
  FeatureWriterOptions newer = options;
  newer.output = old;
  EXPECT_THAT(error_of(newer), HasSubstr("does not record with_stability"));
  EXPECT_THAT(error_of(newer), HasSubstr(old + " does not record"));
  // npz: the settings file, checked with and without --resume.
  FeatureWriterOptions npz;
  npz.format = FeatureFormat::kNpz;
  npz.output = (dir / "npz").string();
  npz.attributes = {{"detector", "shi-tomasi"}};
  FeatureWriter::Create(npz)->Write(MakeFeatures("a.jpg", 1, 0, false));
  EXPECT_TRUE(fs::exists(dir / "npz" / "ness_settings.json"));
  npz.attributes["detector"] = "harris";
  EXPECT_THAT(error_of(npz),
              HasSubstr("was made with detector = shi-tomasi, this run has "
                        "detector = harris; its feature files would mix"));
  npz.resume = true;
  EXPECT_THAT(error_of(npz), HasSubstr("resume only with the same settings"));
  fs::remove(dir / "npz" / "ness_settings.json");
  EXPECT_THAT(error_of(npz), HasSubstr("records no settings"));
}

TEST(FeatureIoTest, BadNamesAreRejected) {
  FeatureWriterOptions options;
  options.output = (test::ScratchDir() / "f.h5").string();
  auto writer = FeatureWriter::Create(options);
  for (const char* name : {"", "/abs.jpg", "a/../b.jpg", "a//b.jpg", "a/./b.jpg", "dir/"}) {
    EXPECT_THROW(writer->Write(MakeFeatures(name, 1, 0, false)), InvalidArgument) << name;
  }
}

TEST(FeatureIoTest, NpzReadBackWithNumpyAndDeterministic) {
  const fs::path dir = test::ScratchDir();
  const auto a = MakeFeatures("sub/a.jpg", 11, 128, true);
  FeatureWriterOptions options;
  options.format = FeatureFormat::kNpz;
  options.output = (dir / "npz").string();
  auto writer = FeatureWriter::Create(options);
  writer->Write(a);
  writer->Commit();
  const fs::path path = dir / "npz" / "sub" / "a.jpg.npz";
  EXPECT_EQ(writer->PathFor("sub/a.jpg"), path.string());
  ASSERT_TRUE(fs::exists(path));
  const auto dump = PythonDump("npz", path);
  ExpectArraysMatch(dump["npz"], a);
  std::ifstream first(path, std::ios::binary);
  const std::string bytes1((std::istreambuf_iterator<char>(first)), {});
  writer->Write(a);
  std::ifstream second(path, std::ios::binary);
  const std::string bytes2((std::istreambuf_iterator<char>(second)), {});
  EXPECT_EQ(bytes1, bytes2);
  EXPECT_EQ(std::distance(fs::directory_iterator(dir / "npz" / "sub"), {}), 1);
}

TEST(FeatureIoTest, NpyMapReadBackWithNumpy) {
  const fs::path dir = test::ScratchDir();
  cv::Mat map(3, 5, CV_32F);
  for (int i = 0; i < 15; ++i) map.at<float>(i / 5, i % 5) = 0.25f * static_cast<float>(i) - 1.f;
  WriteNpyMap((dir / "m" / "a.jpg.npy").string(), map);
  const auto dump = PythonDump("npy", dir / "m" / "a.jpg.npy");
  EXPECT_EQ(dump["npy"]["map"]["shape"], nlohmann::json({3, 5}));
  EXPECT_EQ(dump["npy"]["map"]["dtype"], "<f4");
  for (int i = 0; i < 15; ++i)
    EXPECT_EQ(dump["npy"]["map"]["data"][i].get<float>(), map.at<float>(i / 5, i % 5));
  EXPECT_THROW(WriteNpyMap((dir / "x.npy").string(), cv::Mat(2, 2, CV_8U)), InvalidArgument);
}

TEST(FeatureIoTest, ColmapTextFormat) {
  const fs::path dir = test::ScratchDir();
  auto a = MakeFeatures("a.jpg", 4, 128, false);
  a.descriptors.at<float>(0, 0) = 300.f;  // clamped to 255
  FeatureWriterOptions options;
  options.format = FeatureFormat::kColmap;
  options.output = (dir / "colmap").string();
  auto writer = FeatureWriter::Create(options);
  writer->Write(a);
  std::ifstream in(dir / "colmap" / "a.jpg.txt");
  int n = 0, d = 0;
  in >> n >> d;
  EXPECT_EQ(n, 4);
  EXPECT_EQ(d, 128);
  for (int i = 0; i < n; ++i) {
    float x, y, scale, orientation;
    in >> x >> y >> scale >> orientation;
    EXPECT_EQ(x, a.keypoints[i].x);  // COLMAP and ness share the pixel-centre convention
    EXPECT_EQ(y, a.keypoints[i].y);
    EXPECT_EQ(scale, 2.5f);
    EXPECT_EQ(orientation, 0.f);
    for (int j = 0; j < 128; ++j) {
      int v = -1;
      in >> v;
      const int expected = std::min(255, static_cast<int>(a.descriptors.at<float>(i, j)));
      ASSERT_EQ(v, expected) << i << " " << j;
    }
  }
  EXPECT_TRUE(static_cast<bool>(in));
  std::string rest;
  in >> rest;
  EXPECT_EQ(rest, "");

  auto root = MakeFeatures("r.jpg", 1, 128, false);
  root.descriptor_kind = "rootsift";
  root.descriptors.setTo(0.1f);
  writer->Write(root);
  std::ifstream rin(dir / "colmap" / "r.jpg.txt");
  std::string line;
  std::getline(rin, line);
  std::getline(rin, line);
  EXPECT_THAT(line, HasSubstr(" 0 51 51 "));  // round(512 * 0.1)

  try {
    writer->Write(MakeFeatures("b.jpg", 3, 0, false));
    ADD_FAILURE();
  } catch (const InvalidArgument& e) {
    EXPECT_THAT(e.what(), HasSubstr("--descriptor sift or rootsift"));
  }
  EXPECT_FALSE(fs::exists(dir / "colmap" / "b.jpg.txt"));
}

TEST(FeatureIoTest, PerImageResumeSeesExistingFiles) {
  const fs::path dir = test::ScratchDir();
  FeatureWriterOptions options;
  options.format = FeatureFormat::kNpz;
  options.output = (dir / "npz").string();
  FeatureWriter::Create(options)->Write(MakeFeatures("a.jpg", 1, 0, false));
  EXPECT_FALSE(FeatureWriter::Create(options)->Contains("a.jpg"));
  options.resume = true;
  EXPECT_TRUE(FeatureWriter::Create(options)->Contains("a.jpg"));
  EXPECT_FALSE(FeatureWriter::Create(options)->Contains("b.jpg"));
  std::ofstream(dir / "file") << "x";
  options.output = (dir / "file").string();
  EXPECT_THROW(FeatureWriter::Create(options), IoError);
}

TEST(FeatureIoTest, DrawKeypointsMarksKeypointPixels) {
  cv::Mat grey(40, 50, CV_16UC1, cv::Scalar(0));
  Keypoint k;
  k.x = 20.5f;
  k.y = 10.5f;
  const cv::Mat drawn = DrawKeypoints(grey, {k});
  EXPECT_EQ(drawn.type(), CV_8UC3);
  EXPECT_EQ(drawn.size(), grey.size());
  EXPECT_GT(drawn.at<cv::Vec3b>(10, 23)[2], 100);  // on the radius-3 circle around (20, 10)
  EXPECT_EQ(drawn.at<cv::Vec3b>(10, 20)[2], 0);    // centre untouched
  EXPECT_EQ(drawn.at<cv::Vec3b>(30, 40)[2], 0);
}

}  // namespace
}  // namespace ness
