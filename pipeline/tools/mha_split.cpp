#include "pipeline/tools/mha_split.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cstdio>
#include <fstream>
#include <iterator>
#include <sstream>
#include <stdexcept>

#include "pipeline/sources/mha_pose_source.h"
#include "pipeline/sources/mha_sequence.h"

namespace echosight {

namespace {

bool split_ends_with(const std::string& s, const std::string& suffix) {
  return s.size() >= suffix.size() &&
         s.compare(s.size() - suffix.size(), suffix.size(), suffix) == 0;
}

// A per-frame transform field ("Seq_Frame0012_ProbeToTrackerTransform[Status] = ...").
bool split_is_transform_line(const std::string& line) {
  const auto eq = line.find('=');
  if (line.rfind("Seq_Frame", 0) != 0 || eq == std::string::npos) return false;
  std::string key = line.substr(0, eq);
  key.erase(key.find_last_not_of(" \t") + 1);
  return split_ends_with(key, "Transform") || split_ends_with(key, "TransformStatus");
}

std::string split_key(std::size_t sample, const std::string& name) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "Seq_Frame%04zu_", sample);
  return buf + name;
}

std::string split_matrix_text(const Eigen::Matrix4d& m) {
  std::string s;
  char buf[32];
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) {
      std::snprintf(buf, sizeof buf, "%s%.10g", s.empty() ? "" : " ", m(r, c));
      s += buf;
    }
  return s;
}

// The transform between two frames' (a at 0, b at 1) at fraction f; false where either is not
// usable (PLUS then writes the sample INVALID).
bool split_interpolate(const MhaTransform& a, const MhaTransform& b, double f,
                       Eigen::Matrix4d* out) {
  if (a.state != MhaTransform::State::kOk || b.state != MhaTransform::State::kOk) return false;
  Eigen::Matrix3d ra, rb;
  if (!mha_nearest_rotation(a.matrix.topLeftCorner<3, 3>(), 0.05, &ra) ||
      !mha_nearest_rotation(b.matrix.topLeftCorner<3, 3>(), 0.05, &rb))
    return false;
  const Eigen::Quaterniond q = Eigen::Quaterniond(ra).slerp(f, Eigen::Quaterniond(rb));
  out->setIdentity();
  out->topLeftCorner<3, 3>() = q.toRotationMatrix();
  out->topRightCorner<3, 1>() =
      (1 - f) * a.matrix.topRightCorner<3, 1>() + f * b.matrix.topRightCorner<3, 1>();
  return true;
}

struct SplitSample {
  std::string timestamp;
  std::vector<std::pair<std::string, std::string>> fields;  // name -> value, transforms+status
};

}  // namespace

MhaSplitResult split_mha_recording(const std::string& input, const std::string& video_out,
                                   const std::string& tracker_out, const MhaSplitOptions& o) {
  if (o.tracker_upsample < 1 || o.tracker_stride < 1)
    throw std::runtime_error("split: upsample and stride must be at least 1");
  const MhaSequence seq(input);  // validates the input; gives the header's extent
  if (!seq.has_images()) throw std::runtime_error(input + ": no images: already a tracker buffer");
  std::ifstream in(input, std::ios::binary);
  const std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  if (!in && !in.eof()) throw std::runtime_error(input + ": read error");

  // Video buffer: the header without the transform lines, then the data, both unchanged.
  {
    std::ofstream v(video_out, std::ios::binary);
    std::istringstream header(bytes.substr(0, seq.data_offset()));
    std::string line;
    while (std::getline(header, line))
      if (!split_is_transform_line(line)) v << line << '\n';
    v.write(bytes.data() + seq.data_offset(),
            static_cast<std::streamsize>(bytes.size() - seq.data_offset()));
    if (!v) throw std::runtime_error(video_out + ": cannot write");
  }

  // Tracker samples: the frames' own values, with interpolated ones between them.
  const std::vector<std::string> names = seq.transform_names();
  const std::size_t n = seq.frame_count();
  const int u = o.tracker_upsample;
  std::vector<SplitSample> all;
  for (std::size_t i = 0; i < n; ++i) {
    SplitSample s;
    s.timestamp = *seq.frame_field(i, "Timestamp");
    for (const std::string& name : names)
      for (const std::string suffix : {"Transform", "TransformStatus"})
        if (const std::string* v = seq.frame_field(i, name + suffix))
          s.fields.emplace_back(name + suffix, *v);
    all.push_back(std::move(s));
    if (i + 1 == n) break;
    for (int k = 1; k < u; ++k) {
      const double f = static_cast<double>(k) / u;
      SplitSample m;
      char ts[48];
      std::snprintf(ts, sizeof ts, "%.9f", (1 - f) * seq.timestamp(i) + f * seq.timestamp(i + 1));
      m.timestamp = ts;
      for (const std::string& name : names) {
        Eigen::Matrix4d t;
        const bool ok = split_interpolate(seq.transform_lookup(i, name),
                                          seq.transform_lookup(i + 1, name), f, &t);
        m.fields.emplace_back(name + "Transform",
                              split_matrix_text(ok ? t : Eigen::Matrix4d::Identity()));
        m.fields.emplace_back(name + "TransformStatus", ok ? "OK" : "INVALID");
      }
      all.push_back(std::move(m));
    }
  }
  std::vector<SplitSample> kept;
  for (std::size_t k = 0; k < all.size(); k += static_cast<std::size_t>(o.tracker_stride))
    kept.push_back(all[k]);

  MhaSplitResult r;
  r.video_frames = n;
  r.tracker_samples = kept.size();
  const std::string status = o.invalid_transform + "TransformStatus";
  for (std::size_t k : o.invalid) {
    if (k >= kept.size())
      throw std::runtime_error("split: --invalid " + std::to_string(k) +
                               ": the tracker buffer has " + std::to_string(kept.size()) +
                               " samples");
    bool found = false;
    for (auto& [name, value] : kept[k].fields)
      if (name == status) {
        found = true;
        if (value != "INVALID") ++r.marked_invalid;
        value = "INVALID";
      }
    if (!found) {
      kept[k].fields.emplace_back(status, "INVALID");
      ++r.marked_invalid;
    }
  }

  std::ofstream t(tracker_out, std::ios::binary);
  t << "ObjectType = Image\nNDims = 3\nAnatomicalOrientation = RAI\nBinaryData = True\n"
       "BinaryDataByteOrderMSB = False\nCompressedData = False\n"
    << "DimSize = 0 0 " << kept.size() << "\n"
    << "ElementSpacing = 1 1 1\nOffset = 0 0 0\nTransformMatrix = 1 0 0 0 1 0 0 0 1\n"
       "ElementType = MET_UCHAR\nKinds = domain domain list\n";
  for (std::size_t k = 0; k < kept.size(); ++k) {
    for (const auto& [name, value] : kept[k].fields)
      t << split_key(k, name) << " = " << value << "\n";
    t << split_key(k, "Timestamp") << " = " << kept[k].timestamp << "\n";
  }
  t << "ElementDataFile = LOCAL\n";
  if (!t) throw std::runtime_error(tracker_out + ": cannot write");
  return r;
}

}  // namespace echosight
