#include "pipeline/apps/object_outputs.h"

#include <Eigen/Core>
#include <algorithm>
#include <cinttypes>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <limits>
#include <sstream>
#include <stdexcept>
#include <vector>

#include "inference/completion/completion_metrics.h"
#include "inference/seg_classes.h"
#include "pipeline/sim/simulation.h"

namespace echosight {

namespace object_outputs_detail {

// 1 airplane (body, wing, tail, engine), 2 ship (hull, deck, superstructure), 0 none. The
// simulator's part labels are the same numbers, plus its funnel (8), a ship part.
int family_of(int label) noexcept { return label <= 0 ? 0 : label <= 4 ? 1 : label <= 8 ? 2 : 0; }
const char* family_name(int f) noexcept { return f == 1 ? "airplane" : f == 2 ? "ship" : "none"; }

#pragma pack(push, 1)
struct LabelledPoint {
  float x, y, z;
  std::uint32_t label;
};
struct CompletedPointRecord {
  float x, y, z;
  std::uint32_t label;
  std::uint8_t measured;
};
#pragma pack(pop)

template <class Record>
void write_ply(const std::string& path, const std::string& comment, const std::string& properties,
               const std::vector<Record>& r) {
  std::ofstream f(path, std::ios::binary);
  if (!f) throw std::runtime_error(path + ": cannot open for writing");
  f << "ply\nformat binary_little_endian 1.0\ncomment " << comment << "\nelement vertex "
    << r.size() << "\n"
    << properties << "end_header\n";
  f.write(reinterpret_cast<const char*>(r.data()),
          static_cast<std::streamsize>(r.size() * sizeof(Record)));
  f.close();
  if (!f) throw std::runtime_error(path + ": write failed");
}

template <class Record>
Eigen::Vector3f xyz_of(const Record& r) noexcept {
  const float x = r.x, y = r.y, z = r.z;
  return Eigen::Vector3f(x, y, z);
}

double seconds_since(TimeNs t, TimeNs t0) noexcept {
  return t > 0 && t0 > 0 ? seconds_from_ns(t - t0) : 0.0;
}

void json_score(std::ostringstream& j, const completion::CompletionScore& s, double diagonal_m) {
  char buf[256];
  std::snprintf(buf, sizeof buf,
                "{\"cd_l1_mm\": %.4f, \"cd_l1_normalised\": %.4f, \"fscore_1pct\": %.4f, "
                "\"precision\": %.4f, \"recall\": %.4f}",
                s.cd_l1, diagonal_m > 0 ? s.cd_l1 / diagonal_m : 0.0, s.fscore, s.precision,
                s.recall);
  j << buf;
}

}  // namespace object_outputs_detail

std::string write_object_outputs(const LatestResults& results, const std::string& dir,
                                 const ObjectOutputOptions& o) {
  using namespace object_outputs_detail;
  const SegmentationMsg* seg = results.segmentation();
  const CompletedObjectMsg* done = results.completion();
  std::ostringstream j;
  j << "{\n  \"schema\": \"echosight.objects/1\",\n  \"segmentations\": " << results.segmentations()
    << ",\n  \"completions\": " << results.completions() << ",\n  \"objects\": [";

  // The cut-out object: the last segmentation's points with an object part label.
  std::vector<LabelledPoint> object;
  std::uint64_t parts[seg::kSegClassCount] = {};
  Eigen::Vector3f lo = Eigen::Vector3f::Constant(std::numeric_limits<float>::max());
  Eigen::Vector3f hi = -lo;
  if (seg)
    for (std::size_t i = 0; i < seg->count; ++i) {
      const int label = seg->labels[i];
      if (label <= 0 || label >= seg::kSegClassCount) continue;
      const float* p = seg->xyz + 3 * i;
      object.push_back({p[0], p[1], p[2], static_cast<std::uint32_t>(label)});
      ++parts[label];
      lo = lo.cwiseMin(Eigen::Vector3f(p[0], p[1], p[2]));
      hi = hi.cwiseMax(Eigen::Vector3f(p[0], p[1], p[2]));
    }
  write_ply(dir + "/object.ply",
            "echosight object of interest: metres, base frame; label = part label "
            "(inference/seg_classes.h: 1 body 2 wing 3 tail 4 engine 5 hull 6 deck 7 "
            "superstructure)",
            "property float x\nproperty float y\nproperty float z\nproperty uint label\n", object);

  // The completed object: every measured point of the cut-out object (the completer saw a
  // stride of them) and the points the completion inferred.
  std::vector<CompletedPointRecord> completed;
  std::size_t inferred = 0;
  if (done) {
    for (const LabelledPoint& p : object) completed.push_back({p.x, p.y, p.z, p.label, 1});
    for (std::size_t i = 0; i < done->count; ++i) {
      if (done->measured && done->measured[i]) continue;
      completed.push_back({done->xyz[3 * i], done->xyz[3 * i + 1], done->xyz[3 * i + 2],
                           done->labels ? done->labels[i] : 0u, 0});
      ++inferred;
    }
    write_ply(dir + "/object_completed.ply",
              "echosight completed object: metres, base frame; label = part label (of the "
              "nearest measured point for an inferred one); measured = 1 for a measured point of "
              "the object, 0 for one the completion network inferred",
              "property float x\nproperty float y\nproperty float z\nproperty uint label\n"
              "property uchar measured\n",
              completed);
  }

  if (!object.empty()) {
    const SegmentedObject& ob = seg->objects[0];
    const int family = family_of(static_cast<int>(ob.label));
    char buf[512];
    j << "\n    {\n      \"id\": " << ob.id << ",\n      \"class\": \"" << family_name(family)
      << "\",\n      \"label\": " << ob.label << ",\n      \"label_name\": \""
      << seg::seg_class_name(static_cast<int>(ob.label)) << "\",\n";
    std::snprintf(buf, sizeof buf, "      \"score\": %.4f,\n      \"points\": %zu,\n", ob.score,
                  object.size());
    j << buf << "      \"parts\": {";
    const char* sep = "";
    for (int c = 1; c < seg::kSegClassCount; ++c)
      if (parts[c]) {
        j << sep << "\"" << seg::seg_class_name(c) << "\": " << parts[c];
        sep = ", ";
      }
    std::snprintf(buf, sizeof buf,
                  "},\n      \"bbox_min_m\": [%.5f, %.5f, %.5f],\n      \"bbox_max_m\": [%.5f, "
                  "%.5f, %.5f],\n",
                  lo.x(), lo.y(), lo.z(), hi.x(), hi.y(), hi.z());
    j << buf;
    std::snprintf(
        buf, sizeof buf,
        "      \"first_detected\": {\"cycle\": %" PRIu64
        ", \"t_capture_ns\": %lld, \"s_since_start\": %.3f},\n"
        "      \"last_segmented\": {\"cycle\": %" PRIu64
        ", \"t_capture_ns\": %lld, \"s_since_start\": %.3f},\n",
        results.first_detected_cycle(), static_cast<long long>(results.first_detected_capture_ns()),
        seconds_since(results.first_detected_capture_ns(), o.t_start_ns), seg->cycle,
        static_cast<long long>(seg->t_capture_ns), seconds_since(seg->t_capture_ns, o.t_start_ns));
    j << buf << "      \"completion\": ";
    if (!done) {
      j << "null";
    } else {
      std::snprintf(buf, sizeof buf,
                    "{\n        \"cycle\": %" PRIu64
                    ", \"t_capture_ns\": %lld, \"s_since_start\": %.3f,\n        "
                    "\"network_input_points\": %zu, \"network_output_points\": %zu,\n        "
                    "\"points\": %zu, \"measured\": %zu, \"inferred\": %zu,\n        "
                    "\"truth\": ",
                    done->cycle, static_cast<long long>(done->t_capture_ns),
                    seconds_since(done->t_capture_ns, o.t_start_ns), done->input_points,
                    done->count, completed.size(), completed.size() - inferred, inferred);
      j << buf;
      if (!o.sim) {
        j << "null";
      } else {
        // The simulator's whole surface of the object's family: what the completion should
        // reach, the side the sensor never saw included.
        std::vector<Eigen::Vector3f> truth, predicted, measured_only;
        for (const TruthPoint& t : o.sim->scene().sample_surface(o.truth_spacing_m))
          if (family_of(t.label) == family && family != 0)
            truth.emplace_back(static_cast<float>(t.position.x()),
                               static_cast<float>(t.position.y()),
                               static_cast<float>(t.position.z()));
        // By value: the records are packed, a reference to their fields may be misaligned.
        for (const CompletedPointRecord& p : completed) predicted.push_back(xyz_of(p));
        for (const LabelledPoint& p : object) measured_only.push_back(xyz_of(p));
        if (truth.empty()) {
          j << "null";
        } else {
          Eigen::Vector3f tlo = truth[0], thi = truth[0];
          for (const auto& p : truth) tlo = tlo.cwiseMin(p), thi = thi.cwiseMax(p);
          const double diagonal = (thi - tlo).norm();
          j << "{\"points\": " << truth.size() << ", \"spacing_m\": " << o.truth_spacing_m
            << ",\n          \"completed\": ";
          json_score(j, completion::score_completion(predicted, truth), diagonal);
          j << ",\n          \"measured_only\": ";
          json_score(j, completion::score_completion(measured_only, truth), diagonal);
          j << "}";
        }
      }
      j << "\n      }";
    }
    j << "\n    }\n  ";
  }
  j << "]\n}\n";
  const std::string text = j.str();
  std::ofstream f(dir + "/objects.json");
  f << text;
  f.close();
  if (!f) throw std::runtime_error(dir + "/objects.json: write failed");
  return text;
}

}  // namespace echosight
