// MhaSequence: the real PLUS recordings read correctly, and every kind of damaged file gives a
// clear error (naming the file and the key) or a clean end of data, never a crash.
#include "pipeline/sources/mha_sequence.h"

#include <gtest/gtest.h>
#include <unistd.h>
#include <zlib.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "tests/unit/plus_test_data.h"

namespace echosight {
namespace {

using test::drop_line;
using test::kNwire;
using test::kUltrasonix;
using test::replace;
using test::slurp;

namespace fs = std::filesystem;

// Header text and data block of a metafile (split after "ElementDataFile = LOCAL\n").
struct Parts {
  std::string header;
  std::string data;
};
Parts split(const std::string& file) {
  const auto p = file.find("ElementDataFile = LOCAL\n");
  const auto e = p + std::string("ElementDataFile = LOCAL\n").size();
  return {file.substr(0, e), file.substr(e)};
}

std::string zlib_compress(const std::string& raw) {
  uLongf n = compressBound(raw.size());
  std::string out(n, '\0');
  compress2(reinterpret_cast<Bytef*>(out.data()), &n, reinterpret_cast<const Bytef*>(raw.data()),
            raw.size(), 6);
  out.resize(n);
  return out;
}

// A small synthetic sequence: w x h x frames, pixel (f, i) = (f * 31 + i) & 0xff.
std::string pixels(int w, int h, int frames) {
  std::string raw(static_cast<std::size_t>(w) * h * frames, '\0');
  for (std::size_t i = 0; i < raw.size(); ++i) raw[i] = static_cast<char>((i * 7 + i / 13) & 0xff);
  return raw;
}
std::string make_mha(int w, int h, int frames, bool compressed, std::string* raw_out = nullptr) {
  const std::string raw = pixels(w, h, frames);
  if (raw_out) *raw_out = raw;
  const std::string data = compressed ? zlib_compress(raw) : raw;
  std::ostringstream s;
  s << "ObjectType = Image\nNDims = 3\nBinaryData = True\nBinaryDataByteOrderMSB = False\n"
    << "CompressedData = " << (compressed ? "True" : "False") << "\n";
  if (compressed) s << "CompressedDataSize = " << data.size() << "\n";
  s << "DimSize = " << w << " " << h << " " << frames << "\n"
    << "ElementSpacing = 1 1 1\nElementType = MET_UCHAR\nUltrasoundImageOrientation = MFA\n";
  for (int f = 0; f < frames; ++f) {
    char k[32];
    std::snprintf(k, sizeof k, "Seq_Frame%04d_", f);
    s << k << "ProbeToTrackerTransform = 1 0 0 " << f << " 0 1 0 0 0 0 1 0 0 0 0 1\n"
      << k << "ProbeToTrackerTransformStatus = OK\n"
      << k << "Timestamp = " << 10.0 + 0.1 * f << "\n"
      << k << "ImageStatus = OK\n";
  }
  s << "ElementDataFile = LOCAL\n" << data;
  return s.str();
}

class MhaTemp : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("echosight_mha_" + std::to_string(::getpid()) + "_" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  std::string write(const std::string& name, const std::string& bytes) {
    const std::string p = (dir_ / name).string();
    std::ofstream(p, std::ios::binary) << bytes;
    return p;
  }
  // open() must throw std::runtime_error whose message contains every needle.
  void expect_open_error(const std::string& path, std::initializer_list<const char*> needles) {
    try {
      MhaSequence seq(path);
      ADD_FAILURE() << path << ": opened, expected an error";
    } catch (const std::runtime_error& e) {
      const std::string msg = e.what();
      EXPECT_NE(msg.find(path), std::string::npos) << "message does not name the file: " << msg;
      for (const char* n : needles)
        EXPECT_NE(msg.find(n), std::string::npos) << "'" << n << "' not in: " << msg;
    }
  }
  fs::path dir_;
};

TEST(MhaSequence, ReadsUltrasonixUncompressed) {
  MhaSequence seq(kUltrasonix);
  EXPECT_EQ(seq.width(), 820);
  EXPECT_EQ(seq.height(), 616);
  EXPECT_EQ(seq.frame_count(), 5u);
  EXPECT_FALSE(seq.compressed());
  EXPECT_EQ(seq.image_orientation(), "MFA");
  const double ts[] = {98.0, 98.01, 98.02, 99.03, 99.04};
  for (std::size_t i = 0; i < 5; ++i) {
    EXPECT_DOUBLE_EQ(seq.timestamp(i), ts[i]);
    EXPECT_TRUE(seq.image_ok(i));
  }
  EXPECT_TRUE(seq.transform_names().empty());
  EXPECT_FALSE(seq.transform(0, "ProbeToTracker"));
  EXPECT_EQ(seq.transform_lookup(0, "ProbeToTracker").state, MhaTransform::State::kMissing);

  // Pixels equal the bytes after the header, read independently.
  const std::string file = slurp(kUltrasonix);
  ASSERT_EQ(file.size(), seq.data_offset() + 5 * seq.frame_bytes());
  std::vector<std::uint8_t> frame(seq.frame_bytes());
  for (std::size_t i = 0; i < 5; ++i) {
    ASSERT_TRUE(seq.read_next_frame(frame.data())) << seq.error();
    EXPECT_EQ(0, std::memcmp(frame.data(), file.data() + seq.data_offset() + i * frame.size(),
                             frame.size()))
        << "frame " << i;
  }
  EXPECT_FALSE(seq.read_next_frame(frame.data()));
  EXPECT_FALSE(seq.failed()) << seq.error();
}

TEST(MhaSequence, ReadsNwireCompressedWithTransforms) {
  MhaSequence seq(kNwire);
  EXPECT_EQ(seq.width(), 820);
  EXPECT_EQ(seq.height(), 616);
  ASSERT_EQ(seq.frame_count(), 97u);
  EXPECT_TRUE(seq.compressed());
  EXPECT_EQ(seq.data_bytes(), 547799u);  // CompressedDataSize
  EXPECT_DOUBLE_EQ(seq.timestamp(0), 345.627957);
  EXPECT_DOUBLE_EQ(seq.timestamp(96), 355.783014);
  for (std::size_t i = 1; i < seq.frame_count(); ++i)
    EXPECT_GT(seq.timestamp(i), seq.timestamp(i - 1)) << "frame " << i;
  EXPECT_EQ(seq.transform_names(),
            (std::vector<std::string>{"ProbeToTracker", "ReferenceToTracker", "StylusToTracker"}));

  // Seq_Frame0000_ProbeToTrackerTransform as written in the header.
  const double h[16] = {0.956683,   -0.263308, 0.124204,  -190.886,  0.269031, 0.962616,
                        -0.0315089, -98.0911,  -0.111264, 0.0635588, 0.991756, -1949.07,
                        0,          0,         0,         1};
  const auto m = seq.transform(0, "ProbeToTracker");
  ASSERT_TRUE(m);
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) EXPECT_DOUBLE_EQ((*m)(r, c), h[r * 4 + c]) << r << "," << c;
  EXPECT_TRUE(seq.transform(0, "ProbeToTrackerTransform"));  // suffix accepted
  // The stylus was out of view: status INVALID.
  EXPECT_EQ(seq.transform_lookup(0, "StylusToTracker").state, MhaTransform::State::kInvalid);
  EXPECT_FALSE(seq.transform(0, "StylusToTracker"));

  // Streamed frames equal a one-shot inflate of the whole data block.
  const std::string file = slurp(kNwire);
  std::vector<std::uint8_t> all(97 * seq.frame_bytes());
  uLongf n = all.size();
  ASSERT_EQ(Z_OK, uncompress(all.data(), &n,
                             reinterpret_cast<const Bytef*>(file.data() + seq.data_offset()),
                             seq.data_bytes()));
  ASSERT_EQ(n, all.size());
  std::vector<std::uint8_t> frame(seq.frame_bytes());
  std::size_t allocs_after_first = 0;
  for (std::size_t i = 0; i < 97; ++i) {
    ASSERT_TRUE(seq.read_next_frame(frame.data())) << seq.error();
    if (i == 0) allocs_after_first = seq.inflate_allocations();
    ASSERT_EQ(0, std::memcmp(frame.data(), all.data() + i * frame.size(), frame.size()))
        << "frame " << i;
  }
  EXPECT_FALSE(seq.read_next_frame(frame.data()));
  EXPECT_FALSE(seq.failed()) << seq.error();
  // zlib allocates its state at open and its window during frame 0; nothing after that.
  EXPECT_GT(allocs_after_first, 0u);
  EXPECT_EQ(seq.inflate_allocations(), allocs_after_first);

  // rewind() replays from frame 0 without new allocations.
  ASSERT_TRUE(seq.rewind());
  ASSERT_TRUE(seq.read_next_frame(frame.data()));
  EXPECT_EQ(0, std::memcmp(frame.data(), all.data(), frame.size()));
  EXPECT_EQ(seq.inflate_allocations(), allocs_after_first);
}

TEST(MhaSequence, HeaderValueAndMove) {
  MhaSequence a(kNwire);
  ASSERT_NE(a.header_value("ElementType"), nullptr);
  EXPECT_EQ(*a.header_value("ElementType"), "MET_UCHAR");
  EXPECT_EQ(a.header_value("NoSuchKey"), nullptr);
  MhaSequence b = std::move(a);  // the z_stream lives on the heap: moving keeps it valid
  std::vector<std::uint8_t> frame(b.frame_bytes());
  EXPECT_TRUE(b.read_next_frame(frame.data())) << b.error();
  EXPECT_THROW(b.timestamp(97), std::out_of_range);
}

TEST_F(MhaTemp, SyntheticRoundTrip) {
  for (bool compressed : {false, true}) {
    std::string raw;
    const std::string p = write("s.mha", make_mha(7, 5, 4, compressed, &raw));
    MhaSequence seq(p);
    ASSERT_EQ(seq.frame_count(), 4u);
    std::vector<std::uint8_t> f(seq.frame_bytes());
    for (int i = 0; i < 4; ++i) {
      ASSERT_TRUE(seq.read_next_frame(f.data())) << seq.error();
      EXPECT_EQ(0, std::memcmp(f.data(), raw.data() + i * 35, 35));
      EXPECT_DOUBLE_EQ(seq.transform(i, "ProbeToTracker").value()(0, 3), i);
    }
    EXPECT_FALSE(seq.read_next_frame(f.data()));
    EXPECT_FALSE(seq.failed()) << seq.error();
  }
}

TEST_F(MhaTemp, OpenErrorsNameFileAndKey) {
  expect_open_error((dir_ / "missing.mha").string(), {"cannot open"});
  expect_open_error(write("empty.mha", ""), {"empty file"});
  expect_open_error(dir_.string(), {"is a directory"});

  const std::string us = slurp(kUltrasonix);
  const Parts p = split(us);
  // Header cut in the middle of the per-frame fields.
  expect_open_error(write("trunc_header.mha", us.substr(0, 500)), {"ElementDataFile", "missing"});
  // ElementDataFile line removed: the parser runs into the pixel bytes.
  expect_open_error(write("no_datafile.mha", drop_line(p.header, "ElementDataFile") + p.data),
                    {"binary byte", "ElementDataFile"});
  expect_open_error(write("external.mha", replace(us, "= LOCAL", "= frames.raw")),
                    {"ElementDataFile", "only LOCAL"});
  expect_open_error(write("dim2.mha", replace(us, "DimSize = 820 616                      5",
                                              "DimSize = 820 616")),
                    {"line 8", "DimSize", "needs 3 numbers"});
  expect_open_error(write("dimx.mha", replace(us, "DimSize = 820 616", "DimSize = 820 6x6")),
                    {"DimSize", "not integers"});
  expect_open_error(write("dim0.mha", replace(us, "DimSize = 820 616", "DimSize = 0 616")),
                    {"DimSize", "width and height"});
  expect_open_error(
      write("dimneg.mha", replace(us, "616                      5", "616                      -5")),
      {"DimSize", "frame count"});
  // DimSize claims more frames than the data holds (and there are no fields for frame 5).
  expect_open_error(
      write("dimbig.mha", replace(us, "616                      5", "616                      6")),
      {"DimSize", "needs 3030720 bytes", "holds 2525600", "truncated"});
  expect_open_error(
      write("dimsmall.mha",
            replace(p.header, "616                      5", "616                      4") + p.data),
      {"DimSize", "holds 2525600", "DimSize too small"});
  // Data cut in the middle of frame 3: detected at open from the file size.
  expect_open_error(write("trunc_data.mha", us.substr(0, us.size() - 820 * 616 - 1000)),
                    {"DimSize", "truncated data"});
  expect_open_error(write("ushort.mha", replace(us, "MET_UCHAR", "MET_USHORT")),
                    {"ElementType", "only MET_UCHAR"});
  expect_open_error(
      write("rgb.mha", replace(us, "ElementNumberOfChannels = 1", "ElementNumberOfChannels = 3")),
      {"ElementNumberOfChannels", "only 1 channel"});
  expect_open_error(write("msb.mha", replace(us, "BinaryDataByteOrderMSB = False",
                                             "BinaryDataByteOrderMSB = Maybe")),
                    {"BinaryDataByteOrderMSB", "not True/False"});
  expect_open_error(write("ndims.mha", replace(us, "NDims = 3", "NDims = 4")), {"NDims"});
  expect_open_error(write("nondims.mha", drop_line(p.header, "NDims") + p.data),
                    {"NDims", "missing"});
  expect_open_error(write("noeq.mha", replace(us, "Offset = 0 0 0", "Offset 0 0 0")),
                    {"line 13", "expected 'Key = Value'"});
  expect_open_error(write("dup.mha", replace(us, "Offset = 0 0 0", "NDims = 3")),
                    {"NDims", "duplicate key"});
  expect_open_error(
      write("badseq.mha", replace(us, "Seq_Frame0001_ImageStatus", "Seq_FrameX_ImageStatus")),
      {"Seq_FrameX_ImageStatus", "malformed per-frame key"});
}

TEST_F(MhaTemp, PerFrameFieldErrors) {
  const std::string us = slurp(kUltrasonix);
  expect_open_error(write("no_ts.mha", drop_line(us, "Seq_Frame0002_Timestamp")),
                    {"Seq_Frame0002_Timestamp", "missing"});
  expect_open_error(write("bad_ts.mha", replace(us, "= 98.020000", "= 98.02.0")),
                    {"Seq_Frame0002_Timestamp", "not a finite number"});
  expect_open_error(write("nan_ts.mha", replace(us, "= 98.020000", "= nan")),
                    {"Seq_Frame0002_Timestamp", "not a finite number"});
  // A field for a frame beyond DimSize.
  expect_open_error(
      write("beyond.mha", replace(us, "Seq_Frame0004_ImageStatus = OK",
                                  "Seq_Frame0004_ImageStatus = OK\nSeq_Frame0009_Timestamp = 1")),
      {"Seq_Frame0009_Timestamp", "DimSize has 5 frames"});

  // Transform values are checked per frame (the pose source counts them), not at open.
  std::string nw = slurp(kNwire);
  nw = replace(nw, "Seq_Frame0003_ProbeToTrackerTransform = 0.955505",
               "Seq_Frame0003_ProbeToTrackerTransform = zero");
  nw = replace(nw, "Seq_Frame0004_ProbeToTrackerTransform = ",
               "Seq_Frame0004_ProbeToTrackerTransform = nan ");
  nw = replace(nw, "Seq_Frame0005_ProbeToTrackerTransform = 0.9",
               "Seq_Frame0005_ProbeToTrackerTransform = 0 0.9");
  nw = replace(nw, "Seq_Frame0006_ProbeToTrackerTransformStatus = OK",
               "Seq_Frame0006_ProbeToTrackerTransformStatus = INVALID");
  nw = drop_line(nw, "Seq_Frame0007_ProbeToTrackerTransform =");
  nw = replace(nw, "Seq_Frame0008_ImageStatus = OK", "Seq_Frame0008_ImageStatus = INVALID");
  const Parts parts = split(nw);
  MhaSequence seq(write("fields.mha", nw));
  using S = MhaTransform::State;
  EXPECT_EQ(seq.transform_lookup(2, "ProbeToTracker").state, S::kOk);
  EXPECT_EQ(seq.transform_lookup(3, "ProbeToTracker").state, S::kMalformed);
  EXPECT_GT(seq.transform_lookup(3, "ProbeToTracker").line, 0);
  EXPECT_EQ(seq.transform_lookup(4, "ProbeToTracker").state, S::kMalformed);  // 17 numbers
  EXPECT_EQ(seq.transform_lookup(5, "ProbeToTracker").state, S::kMalformed);  // 17 numbers
  EXPECT_EQ(seq.transform_lookup(6, "ProbeToTracker").state, S::kInvalid);
  EXPECT_EQ(seq.transform_lookup(7, "ProbeToTracker").state, S::kMissing);
  EXPECT_FALSE(seq.image_ok(8));
  EXPECT_TRUE(seq.image_ok(9));
  (void)parts;

  std::string nan = replace(slurp(kNwire), "Seq_Frame0001_ProbeToTrackerTransform = 0.956528",
                            "Seq_Frame0001_ProbeToTrackerTransform = nan");
  MhaSequence seq2(write("nan.mha", nan));
  EXPECT_EQ(seq2.transform_lookup(1, "ProbeToTracker").state, S::kNonFinite);
  EXPECT_FALSE(seq2.transform(1, "ProbeToTracker"));
}

TEST_F(MhaTemp, CompressedDataErrors) {
  const std::string nw = slurp(kNwire);
  const Parts p = split(nw);
  // The size field lies (smaller and larger than the data).
  expect_open_error(write("size_small.mha", replace(nw, "CompressedDataSize = 547799",
                                                    "CompressedDataSize = 547000")),
                    {"CompressedDataSize", "says 547000", "holds 547799"});
  expect_open_error(write("size_large.mha", replace(nw, "CompressedDataSize = 547799",
                                                    "CompressedDataSize = 999999")),
                    {"CompressedDataSize", "says 999999", "truncated"});
  expect_open_error(write("size_text.mha",
                          replace(nw, "CompressedDataSize = 547799", "CompressedDataSize = lots")),
                    {"CompressedDataSize", "not a byte count"});
  // The file is cut, size field unchanged: caught at open.
  expect_open_error(write("cut.mha", nw.substr(0, nw.size() - 200000)),
                    {"CompressedDataSize", "truncated"});
  // Not a zlib stream at all.
  std::string garbage = p.data;
  garbage[0] = 'Z';
  garbage[1] = 'Z';
  expect_open_error(write("notzlib.mha", p.header + garbage), {"CompressedData", "zlib"});
  // DimSize far beyond what the compressed bytes can hold.
  expect_open_error(
      write("huge.mha", replace(nw, "DimSize = 820 616 97", "DimSize = 30000 30000 97")),
      {"DimSize", "more than"});
  expect_open_error(
      write("huge2.mha", replace(nw, "DimSize = 820 616 97", "DimSize = 65536 65536 1")),
      {"DimSize", "larger than 1 Gi"});
}

// Damage inside the data block is only visible while streaming: the read fails cleanly.
TEST_F(MhaTemp, CompressedDataDamageStreams) {
  const std::string nw = slurp(kNwire);
  const Parts p = split(nw);
  struct Case {
    const char* name;
    std::string data;
    const char* needle;
  };
  std::string flipped = p.data;
  for (std::size_t i = 200000; i < 200064; ++i) flipped[i] = static_cast<char>(~flipped[i]);
  std::string trailer = p.data;  // corrupt the adler32 only: every frame decodes, the check fails
  trailer[trailer.size() - 1] = static_cast<char>(trailer.back() ^ 0x55);
  const std::string cut = p.data.substr(0, 300000);  // truncated with a size field that agrees
  const Case cases[] = {{"flipped", flipped, "corrupt"},
                        {"trailer", trailer, "corrupt compressed data"},
                        {"cut", cut, "truncated"}};
  for (const Case& c : cases) {
    const std::string header = replace(p.header, "CompressedDataSize = 547799",
                                       "CompressedDataSize = " + std::to_string(c.data.size()));
    MhaSequence seq(write(std::string(c.name) + ".mha", header + c.data));
    std::vector<std::uint8_t> frame(seq.frame_bytes());
    std::size_t good = 0;
    while (seq.read_next_frame(frame.data())) ++good;
    EXPECT_TRUE(seq.failed()) << c.name;
    EXPECT_LT(good, 97u) << c.name;
    EXPECT_NE(std::string(seq.error()).find(c.needle), std::string::npos)
        << c.name << ": " << seq.error();
    EXPECT_NE(std::string(seq.error()).find(c.name), std::string::npos) << seq.error();
    EXPECT_FALSE(seq.read_next_frame(frame.data()));  // stays failed
  }
  // More pixel data than DimSize says.
  const std::string fewer = replace(p.header, "DimSize = 820 616 97", "DimSize = 820 616 96");
  std::string h = fewer;
  h = drop_line(h, "Seq_Frame0096_ProbeToTrackerTransform =");
  h = drop_line(h, "Seq_Frame0096_ProbeToTrackerTransformStatus");
  h = drop_line(h, "Seq_Frame0096_ReferenceToTrackerTransform =");
  h = drop_line(h, "Seq_Frame0096_ReferenceToTrackerTransformStatus");
  h = drop_line(h, "Seq_Frame0096_StylusToTrackerTransform =");
  h = drop_line(h, "Seq_Frame0096_StylusToTrackerTransformStatus");
  h = drop_line(h, "Seq_Frame0096_Timestamp");
  h = drop_line(h, "Seq_Frame0096_ImageStatus");
  MhaSequence seq(write("extra.mha", h + p.data));
  std::vector<std::uint8_t> frame(seq.frame_bytes());
  std::size_t good = 0;
  while (seq.read_next_frame(frame.data())) ++good;
  EXPECT_EQ(good, 95u);  // the last frame is refused: the stream goes on past it
  EXPECT_NE(std::string(seq.error()).find("more pixel data"), std::string::npos) << seq.error();
}

// Random damage to a small file: open throws std::runtime_error or the file streams to a clean
// end or a clean failure. Run under ASan/UBSan this also proves the absence of overruns.
TEST_F(MhaTemp, FuzzedFilesNeverCrash) {
  std::mt19937 rng(1234);
  for (bool compressed : {false, true}) {
    const std::string good = make_mha(16, 8, 5, compressed);
    for (int iter = 0; iter < 400; ++iter) {
      std::string bad = good;
      const int kind = iter % 4;
      if (kind == 0) {
        bad.resize(rng() % bad.size());  // truncate anywhere
      } else if (kind == 1) {
        for (int k = 0; k < 3; ++k) bad[rng() % bad.size()] = static_cast<char>(rng());
      } else if (kind == 2) {
        const std::size_t at = rng() % bad.size();
        bad.insert(at, std::string(1 + rng() % 5, static_cast<char>(rng())));
      } else {
        const std::size_t at = rng() % bad.size();
        bad.erase(at, 1 + rng() % 8);
      }
      const std::string path = write("fuzz.mha", bad);
      try {
        MhaSequence seq(path);
        std::vector<std::uint8_t> frame(seq.frame_bytes());
        std::size_t n = 0;
        while (seq.read_next_frame(frame.data())) ASSERT_LE(++n, seq.frame_count());
        for (std::size_t i = 0; i < seq.frame_count(); ++i) {
          (void)seq.transform_lookup(i, "ProbeToTracker");
          (void)seq.timestamp(i);
        }
      } catch (const std::runtime_error& e) {
        EXPECT_NE(std::string(e.what()).find(path), std::string::npos) << e.what();
      }
    }
  }
}

}  // namespace
}  // namespace echosight
