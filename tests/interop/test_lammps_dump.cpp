// The LAMMPS/LIGGGHTS dump reader (core/interop/lammps_dump.h): dumps written here by hand in
// the layouts LAMMPS writes (dump atom, dump custom in any column order, scaled positions,
// radius instead of diameter, gzip), read back value for value; and every refusal with
// the line it names.
#include <unistd.h>
#include <zlib.h>

#include <filesystem>
#include <fstream>
#include <string>

#include <gtest/gtest.h>

#include "core/interop/lammps_dump.h"

namespace pileflow::interop {
namespace {

namespace fs = std::filesystem;

fs::path temp_file(const std::string& name) {
  const fs::path dir = fs::temp_directory_path() / ("pileflow-dump-" + std::to_string(::getpid()));
  fs::create_directories(dir);
  return dir / name;
}

fs::path write(const std::string& name, const std::string& text) {
  const fs::path path = temp_file(name);
  std::ofstream(path) << text;
  return path;
}

std::string error_of(const fs::path& path) {
  try {
    read_lammps_dump(path.string());
  } catch (const DumpError& e) {
    return e.what();
  }
  return "no error";
}

const char* kBox = "ITEM: BOX BOUNDS pp pp pp\n-10 10\n0 20\n-0.5 0.5\n";

TEST(LammpsDump, CustomColumnsInAnyOrderTwoFrames) {
  const std::string text = std::string("ITEM: TIMESTEP\n100\nITEM: NUMBER OF ATOMS\n2\n") + kBox +
                           "ITEM: ATOMS vy diameter id y type x vx z vz\n"
                           "0.5 0.9 7 1.25 1 -3.5 0.1 0 0\n"
                           "-0.5 1 3 2.5 2 4 0.2 0 0.3\n"
                           "ITEM: TIMESTEP\n200\nITEM: NUMBER OF ATOMS\n1\n" + kBox +
                           "ITEM: ATOMS vy diameter id y type x vx z vz\n1 0.8 7 1 1 -3 0 0 0\n";
  const auto frames = read_lammps_dump(write("custom.dump", text).string());
  ASSERT_EQ(frames.size(), 2u);
  const DumpFrame& f = frames[0];
  EXPECT_EQ(f.step, 100u);
  ASSERT_EQ(f.size(), 2u);
  EXPECT_EQ(f.id[0], 7u);
  EXPECT_EQ(f.id[1], 3u);
  EXPECT_EQ(f.type[1], 2);
  EXPECT_DOUBLE_EQ(f.x[0], -3.5);
  EXPECT_DOUBLE_EQ(f.y[0], 1.25);
  EXPECT_DOUBLE_EQ(f.x[1], 4.0);
  EXPECT_DOUBLE_EQ(f.y[1], 2.5);
  EXPECT_DOUBLE_EQ(f.diameter[0], 0.9);
  EXPECT_DOUBLE_EQ(f.vx[1], 0.2);
  EXPECT_DOUBLE_EQ(f.vy[1], -0.5);
  EXPECT_DOUBLE_EQ(f.vz[1], 0.3);
  EXPECT_DOUBLE_EQ(f.box_lo[1], 0.0);
  EXPECT_DOUBLE_EQ(f.box_hi[1], 20.0);
  EXPECT_EQ(frames[1].step, 200u);
  EXPECT_DOUBLE_EQ(frames[1].diameter[0], 0.8);
}

TEST(LammpsDump, DumpAtomScaledPositionsAndRadius) {
  // dump atom: "id type xs ys zs" scaled to the box: x = lo + s (hi - lo).
  const std::string text = std::string("ITEM: TIMESTEP\n0\nITEM: NUMBER OF ATOMS\n1\n") + kBox +
                           "ITEM: ATOMS id type xs ys zs radius\n5 1 0.25 0.5 0.5 0.45\n";
  const auto frames = read_lammps_dump(write("atom.dump", text).string());
  ASSERT_EQ(frames.size(), 1u);
  EXPECT_DOUBLE_EQ(frames[0].x[0], -10.0 + 0.25 * 20.0);
  EXPECT_DOUBLE_EQ(frames[0].y[0], 10.0);
  EXPECT_DOUBLE_EQ(frames[0].z[0], 0.0);
  EXPECT_DOUBLE_EQ(frames[0].diameter[0], 0.9);
  EXPECT_FALSE(frames[0].has_velocity());
}

TEST(LammpsDump, ReadsGzipAndSkipsExtraHeaderItems) {
  // LIGGGHTS and newer LAMMPS may add items such as ITEM: TIME before the box.
  const std::string text = std::string("ITEM: TIMESTEP\n3\nITEM: TIME\n0.003\nITEM: NUMBER OF ATOMS\n1\n") + kBox +
                           "ITEM: ATOMS id x y z\n1 1.5 2.5 -0.25\n";
  const fs::path path = temp_file("frames.dump.gz");
  gzFile out = gzopen(path.c_str(), "wb");
  ASSERT_NE(out, nullptr);
  gzwrite(out, text.data(), static_cast<unsigned>(text.size()));
  gzclose(out);
  // The file on disk is compressed (gzip magic 1f 8b), not the text.
  std::ifstream raw(path, std::ios::binary);
  unsigned char magic[2] = {0, 0};
  raw.read(reinterpret_cast<char*>(magic), 2);
  EXPECT_EQ(magic[0], 0x1f);
  EXPECT_EQ(magic[1], 0x8b);
  const auto frames = read_lammps_dump(path.string());
  ASSERT_EQ(frames.size(), 1u);
  EXPECT_EQ(frames[0].step, 3u);
  EXPECT_DOUBLE_EQ(frames[0].z[0], -0.25);
  EXPECT_TRUE(frames[0].diameter.empty());
}

TEST(LammpsDump, RefusesAFileThatIsNotADumpNamingTheLine) {
  const std::string message = error_of(write("profiles.csv", "# pileflow-profiles v1\nt_s,r_mm\n"));
  EXPECT_NE(message.find("profiles.csv:1:"), std::string::npos) << message;
  EXPECT_NE(message.find("expected 'ITEM: TIMESTEP'"), std::string::npos) << message;
  EXPECT_NE(error_of(write("empty.dump", "")).find("empty file"), std::string::npos);
}

TEST(LammpsDump, RefusesAFrameWhoseAtomsDisagreeWithItsHeader) {
  const std::string few = std::string("ITEM: TIMESTEP\n0\nITEM: NUMBER OF ATOMS\n3\n") + kBox +
                          "ITEM: ATOMS id x y z\n1 0 0 0\n2 1 1 1\n";
  const std::string message = error_of(write("few.dump", few));
  EXPECT_NE(message.find("has 2 atom lines, its NUMBER OF ATOMS says 3"), std::string::npos) << message;
  const std::string many = std::string("ITEM: TIMESTEP\n0\nITEM: NUMBER OF ATOMS\n1\n") + kBox +
                           "ITEM: ATOMS id x y z\n1 0 0 0\n2 1 1 1\n";
  const std::string more = error_of(write("many.dump", many));
  EXPECT_NE(more.find("many.dump:11:"), std::string::npos) << more;
  EXPECT_NE(more.find("more atom lines than its NUMBER OF ATOMS (1)"), std::string::npos) << more;
  const std::string short_line = std::string("ITEM: TIMESTEP\n0\nITEM: NUMBER OF ATOMS\n1\n") + kBox +
                                 "ITEM: ATOMS id x y z\n1 0 0\n";
  EXPECT_NE(error_of(write("short.dump", short_line)).find("short.dump:10: expected 4 values"), std::string::npos);
}

TEST(LammpsDump, RefusesMissingColumnsAndNonNumbers) {
  const std::string header = std::string("ITEM: TIMESTEP\n0\nITEM: NUMBER OF ATOMS\n1\n") + kBox;
  const std::string no_id = error_of(write("noid.dump", header + "ITEM: ATOMS type x y z\n1 0 0 0\n"));
  EXPECT_NE(no_id.find("noid.dump:9: missing column 'id'"), std::string::npos) << no_id;
  const std::string no_z = error_of(write("noz.dump", header + "ITEM: ATOMS id x y\n1 0 0\n"));
  EXPECT_NE(no_z.find("missing column 'z'"), std::string::npos) << no_z;
  const std::string some_v = error_of(write("somev.dump", header + "ITEM: ATOMS id x y z vx\n1 0 0 0 1\n"));
  EXPECT_NE(some_v.find("only some of the velocity columns"), std::string::npos) << some_v;
  const std::string text = error_of(write("nan.dump", header + "ITEM: ATOMS id x y z\n1 0 zero 0\n"));
  EXPECT_NE(text.find("nan.dump:10: expected a number for a position, found 'zero'"), std::string::npos) << text;
}

TEST(LammpsDump, RefusesStepsThatDoNotIncrease) {
  const std::string frame = std::string("ITEM: NUMBER OF ATOMS\n1\n") + kBox + "ITEM: ATOMS id x y z\n1 0 0 0\n";
  const std::string text = "ITEM: TIMESTEP\n200\n" + frame + "ITEM: TIMESTEP\n100\n" + frame;
  const std::string message = error_of(write("steps.dump", text));
  EXPECT_NE(message.find("steps.dump:12: time step 100 does not increase (the frame before is 200)"),
            std::string::npos)
      << message;
}

}  // namespace
}  // namespace pileflow::interop
