// PlusConfigXml: the real PLUS device set and broken variants.
#include "pipeline/config/plus_config_xml.h"

#include <gtest/gtest.h>

#include <Eigen/LU>
#include <fstream>
#include <random>
#include <sstream>
#include <stdexcept>
#include <string>

namespace echosight {
namespace {

const std::string kDeviceSet =
    ECHOSIGHT_DATA_DIR "/plus/PlusDeviceSet_NwirePhantomFreehand_vtkVolumeReconstructorTest2.xml";

// parse() must throw std::runtime_error whose message contains every needle.
void expect_parse_error(const std::string& xml, std::initializer_list<const char*> needles) {
  try {
    PlusConfigXml::parse(xml, "test.xml");
    ADD_FAILURE() << "parsed: " << xml;
  } catch (const std::runtime_error& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("test.xml"), std::string::npos) << m;
    for (const char* n : needles)
      EXPECT_NE(m.find(n), std::string::npos) << "'" << n << "' not in: " << m;
  }
}

TEST(PlusConfigXml, ReadsTheNwireDeviceSet) {
  const PlusConfigXml c = PlusConfigXml::load(kDeviceSet);
  ASSERT_EQ(c.transforms().size(), 2u);
  // <Transform From="Image" To="Probe" Matrix="..."/>, values as in the file (CRLF, multi-line).
  const double image_to_probe[16] = {-0.0094, -0.0739,  -0.0028, -103.5322, 0.0774, -0.0076,
                                     -0.0049, -43.1227, 0.0046,  -0.0032,   0.0760, -93.3,
                                     0,       0,        0,       1};
  const Eigen::Matrix4d m = c.transform("Image", "Probe");
  for (int r = 0; r < 4; ++r)
    for (int k = 0; k < 4; ++k) EXPECT_DOUBLE_EQ(m(r, k), image_to_probe[r * 4 + k]);
  EXPECT_EQ(c.transform("Phantom", "Reference"), Eigen::Matrix4d::Identity());
  // Probe -> Image is answered by inversion.
  const auto inv = c.find_transform("Probe", "Image");
  ASSERT_TRUE(inv);
  EXPECT_LT(((*inv) * m - Eigen::Matrix4d::Identity()).cwiseAbs().maxCoeff(), 1e-9);
  EXPECT_FALSE(c.find_transform("Image", "Tracker"));

  const PlusVolumeReconstruction& v = c.volume_reconstruction();
  ASSERT_TRUE(v.present);
  EXPECT_EQ(v.clip_origin_px, (std::array<int, 2>{167, 62}));
  EXPECT_EQ(v.clip_size_px, (std::array<int, 2>{495, 488}));
  EXPECT_EQ(v.output_spacing_mm, (std::array<double, 3>{0.5, 0.5, 0.5}));
  EXPECT_FALSE(v.fan_origin_px);
  EXPECT_FALSE(v.fan_angles_deg);

  // Generic access: the phantom registration is not a CoordinateDefinitions transform.
  const auto* reg = c.find_element("Registration");
  ASSERT_NE(reg, nullptr);
  EXPECT_EQ(reg->parent, "Geometry");
  ASSERT_NE(reg->attribute("MatrixName"), nullptr);
  EXPECT_EQ(*reg->attribute("MatrixName"), "PhantomToPhantomReference");
}

TEST(PlusConfigXml, MissingTransformNamesWhatIsDefined) {
  const PlusConfigXml c = PlusConfigXml::load(kDeviceSet);
  try {
    c.transform("Image", "Tracker");
    FAIL();
  } catch (const std::runtime_error& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find(kDeviceSet), std::string::npos) << m;
    EXPECT_NE(m.find("no transform Image -> Tracker"), std::string::npos) << m;
    EXPECT_NE(m.find("Phantom -> Reference, Image -> Probe"), std::string::npos) << m;
  }
}

TEST(PlusConfigXml, MissingFile) {
  try {
    PlusConfigXml::load("/nonexistent/device.xml");
    FAIL();
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/device.xml: cannot open"), std::string::npos)
        << e.what();
  }
}

TEST(PlusConfigXml, FanAttributesAndEntities) {
  const PlusConfigXml c = PlusConfigXml::parse(
      "<?xml version='1.0'?>\n<!-- a comment with <tags> -->\n"
      "<PlusConfiguration><![CDATA[ <ignored/> ]]>\n"
      "<VolumeReconstruction FanOriginPixel='409.5 20.4' FanAnglesDeg=\"-74.9 74.9\"\n"
      "  FanRadiusStartPixel=\"69\" FanRadiusStopPixel=\"545\" Note=\"a &amp; b &#x41;\"/>\n"
      "</PlusConfiguration>",
      "s.xml");
  const auto& v = c.volume_reconstruction();
  EXPECT_EQ(v.fan_origin_px, (std::array<double, 2>{409.5, 20.4}));
  EXPECT_EQ(v.fan_angles_deg, (std::array<double, 2>{-74.9, 74.9}));
  EXPECT_EQ(v.fan_radius_start_px, 69.0);
  EXPECT_EQ(v.fan_radius_stop_px, 545.0);
  EXPECT_EQ(*c.find_element("VolumeReconstruction")->attribute("Note"), "a & b A");
  EXPECT_EQ(v.line, 4);
}

TEST(PlusConfigXml, BrokenFilesGiveClearErrors) {
  const std::string head = "<PlusConfiguration>\n<CoordinateDefinitions>\n";
  const std::string tail = "</CoordinateDefinitions>\n</PlusConfiguration>\n";
  expect_parse_error(
      head + "<Transform From=\"Image\" To=\"Probe\" Matrix=\"1 0 0 0 1\"/>\n" + tail,
      {"line 3", "Matrix", "5 numbers, expected 16"});
  expect_parse_error(head +
                         "<Transform From=\"Image\" To=\"Probe\" Matrix=\"1 0 0 0 0 1 0 0 0 0 "
                         "1 0 0 0 0 x\"/>\n" +
                         tail,
                     {"line 3", "not numbers"});
  expect_parse_error(head +
                         "<Transform From=\"Image\" To=\"Probe\" Matrix=\"1 0 0 0 0 1 0 0 0 0 "
                         "1 0 0 0 0 nan\"/>\n" +
                         tail,
                     {"not numbers"});
  expect_parse_error(head + "<Transform From=\"Image\" Matrix=\"1\"/>\n" + tail,
                     {"line 3", "From and To"});
  expect_parse_error(head + "<Transform From=\"Image\" To=\"Probe\"/>\n" + tail, {"no Matrix"});
  expect_parse_error(head +
                         "<Transform From=\"Image\" To=\"Probe\" Matrix=\"1 0 0 0 0 1 0 0 0 "
                         "0 1 0 0 0 0 1\"/>\n<Transform From=\"Image\" To=\"Probe\" "
                         "Matrix=\"1 0 0 0 0 1 0 0 0 0 1 0 0 0 0 1\"/>\n" +
                         tail,
                     {"line 4", "defined twice"});
  expect_parse_error(head + "<Transform From=\"Image\n", {"line 3", "unterminated quote"});
  expect_parse_error(head + "<Transform From=Image/>\n" + tail, {"must be quoted"});
  expect_parse_error(head + "<Transform From=\"a\" From=\"b\"/>\n" + tail, {"given twice"});
  expect_parse_error(head + "<!-- open comment\n" + tail, {"line 3", "unterminated comment"});
  expect_parse_error(head + "</PlusConfiguration>\n", {"line 3", "does not match"});
  expect_parse_error(head, {"never closed"});
  expect_parse_error("", {"no XML elements"});
  expect_parse_error("<A x=\"&bogus;\"/>", {"unknown entity"});
  expect_parse_error("<VolumeReconstruction ClipRectangleOrigin=\"1 2 3\"/>",
                     {"ClipRectangleOrigin", "3 numbers, expected 2"});
  expect_parse_error("<VolumeReconstruction ClipRectangleSize=\"1.5 2\"/>",
                     {"ClipRectangleSize", "whole pixels"});
  expect_parse_error("<VolumeReconstruction OutputSpacing=\"0.5 0.5\"/>",
                     {"OutputSpacing", "2 numbers, expected 3"});
}

// Damaged copies of the real file: parse() either succeeds or throws std::runtime_error.
TEST(PlusConfigXml, FuzzedFilesNeverCrash) {
  std::ifstream in(kDeviceSet, std::ios::binary);
  std::ostringstream ss;
  ss << in.rdbuf();
  const std::string good = ss.str();
  std::mt19937 rng(99);
  for (int iter = 0; iter < 2000; ++iter) {
    std::string bad = good;
    if (iter % 3 == 0) {
      bad.resize(rng() % bad.size());
    } else if (iter % 3 == 1) {
      for (int k = 0; k < 4; ++k) bad[rng() % bad.size()] = "<>\"'=&;/ x1!-?["[rng() % 15];
    } else {
      bad.erase(rng() % bad.size(), 1 + rng() % 20);
    }
    try {
      const PlusConfigXml c = PlusConfigXml::parse(bad, "fuzz.xml");
      (void)c.find_transform("Image", "Probe");
    } catch (const std::runtime_error& e) {
      EXPECT_NE(std::string(e.what()).find("fuzz.xml"), std::string::npos) << e.what();
    }
  }
}

}  // namespace
}  // namespace echosight
