#pragma once
// PlusConfigXml: the parts of a PLUS device-set configuration (PlusDeviceSet_*.xml) that this
// project uses: the <CoordinateDefinitions> transforms (e.g. the Image -> Probe calibration,
// pixels to mm) and the <VolumeReconstruction> attributes (clip rectangle, fan, output spacing).
//
// The XML is read by a small hand-written parser (no XML dependency): elements, attributes in
// single or double quotes (values may span lines), the five predefined entities and numeric
// character references, comments, <?...?>, <!DOCTYPE ...> and CDATA. Text content is ignored.
// Broken structure (an unterminated tag, comment or quote, a mismatched closing tag) and bad
// values of the attributes read here throw std::runtime_error naming the file and line.
#include <Eigen/Core>
#include <array>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

namespace echosight {

struct PlusTransform {
  std::string from;  // <Transform From="Image" To="Probe" Matrix="..."/>: p_To = matrix * p_From
  std::string to;
  Eigen::Matrix4d matrix = Eigen::Matrix4d::Identity();  // row-major in the file; mm
  int line = 0;
};

// <VolumeReconstruction .../>; each field is set when the attribute is present.
struct PlusVolumeReconstruction {
  bool present = false;
  int line = 0;
  std::optional<std::array<int, 2>> clip_origin_px;        // ClipRectangleOrigin
  std::optional<std::array<int, 2>> clip_size_px;          // ClipRectangleSize
  std::optional<std::array<double, 3>> output_spacing_mm;  // OutputSpacing
  std::optional<std::array<double, 2>> fan_origin_px;      // FanOriginPixel (or FanOrigin)
  std::optional<std::array<double, 2>> fan_angles_deg;     // FanAnglesDeg (or FanAngles)
  std::optional<double> fan_radius_start_px;               // FanRadiusStartPixel
  std::optional<double> fan_radius_stop_px;                // FanRadiusStopPixel
};

class PlusConfigXml {
 public:
  struct Element {
    std::string name;
    std::string parent;  // name of the enclosing element ("" at the root)
    std::vector<std::pair<std::string, std::string>> attributes;  // entity-decoded values
    int line = 0;
    const std::string* attribute(std::string_view key) const;
  };

  // Throws std::runtime_error: the file cannot be read, broken XML, a <Transform> without
  // From/To/Matrix or with a Matrix that is not 16 finite numbers, a bad VolumeReconstruction
  // attribute.
  static PlusConfigXml load(const std::string& path);
  // `source` names the text in error messages (a path, or "<string>").
  static PlusConfigXml parse(std::string_view xml, const std::string& source);

  const std::string& source() const { return source_; }
  const std::vector<PlusTransform>& transforms() const { return transforms_; }
  // From -> To: the defined transform, or the inverse of a defined To -> From; else nullopt.
  std::optional<Eigen::Matrix4d> find_transform(std::string_view from, std::string_view to) const;
  // As find_transform, but throws std::runtime_error naming the transforms that are defined.
  Eigen::Matrix4d transform(std::string_view from, std::string_view to) const;
  const PlusVolumeReconstruction& volume_reconstruction() const { return volume_; }
  const std::vector<Element>& elements() const { return elements_; }
  const Element* find_element(std::string_view name) const;  // the first one

 private:
  std::string source_;
  std::vector<Element> elements_;
  std::vector<PlusTransform> transforms_;
  PlusVolumeReconstruction volume_;
};

}  // namespace echosight
