#include "inference/completion/completion_eval.h"

#include <chrono>
#include <cmath>
#include <fstream>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <set>

#include "inference/completion/back_projection.h"
#include "inference/completion/projection.h"
#include "inference/dataset/dataset_file.h"
#include "pipeline/imageio/opencv_io.h"

namespace echosight::completion {

std::vector<Eigen::Vector3f> input_points(const CompletionSample& s) {
  std::vector<Eigen::Vector3f> p(s.input_points());
  for (std::size_t i = 0; i < p.size(); ++i)
    p[i] = Eigen::Vector3f(s.input[3 * i], s.input[3 * i + 1], s.input[3 * i + 2]);
  return p;
}

std::vector<Eigen::Vector3f> truth_points(const CompletionSample& s) {
  BackProjectOptions o;
  o.erosion = 0;
  o.sor_k = 0;
  o.on_ray = false;  // the truth views hold exact surface points
  o.view_consistency = false;
  return back_project(s.truth, o);
}

namespace {
void accumulate(CompletionScore& a, const CompletionScore& b) {
  a.cd_l1 += b.cd_l1;
  a.cd_l2 += b.cd_l2;
  a.fscore += b.fscore;
  a.precision += b.precision;
  a.recall += b.recall;
}
CompletionScore divided(CompletionScore a, double n) {
  a.cd_l1 /= n;
  a.cd_l2 /= n;
  a.fscore /= n;
  a.precision /= n;
  a.recall /= n;
  return a;
}
}  // namespace

CompletionEvaluation evaluate_completion(
    const std::vector<CompletionSample>& test,
    const std::vector<std::pair<std::string, CompletionMethod>>& methods,
    const std::function<void(std::size_t, std::size_t)>& progress) {
  CompletionEvaluation e;
  std::set<std::uint32_t> objects;
  std::vector<std::map<std::size_t, std::size_t>> counts(methods.size());
  for (const auto& m : methods) e.methods.emplace_back(m.first, MethodScore{});
  for (std::size_t k = 0; k < test.size(); ++k) {
    const CompletionSample& s = test[k];
    objects.insert(s.object_id);
    const std::vector<Eigen::Vector3f> truth = truth_points(s), in = input_points(s);
    e.truth_points += static_cast<double>(truth.size());
    for (std::size_t m = 0; m < methods.size(); ++m) {
      const auto t0 = std::chrono::steady_clock::now();
      const std::vector<Eigen::Vector3f> out = methods[m].second(s, in);
      const double seconds =
          std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      const CompletionScore sc = score_completion(out, truth);
      MethodScore& ms = e.methods[m].second;
      accumulate(ms.mean, sc);
      accumulate(ms.by_input_points[s.input_points()], sc);
      ++counts[m][s.input_points()];
      ++ms.samples;
      ms.mean_points += static_cast<double>(out.size());
      ms.mean_seconds += seconds;
    }
    if (progress) progress(k + 1, test.size());
  }
  e.samples = test.size();
  e.objects = objects.size();
  if (e.samples) e.truth_points /= static_cast<double>(e.samples);
  for (std::size_t m = 0; m < methods.size(); ++m) {
    MethodScore& ms = e.methods[m].second;
    if (!ms.samples) continue;
    ms.mean = divided(ms.mean, static_cast<double>(ms.samples));
    ms.mean_points /= static_cast<double>(ms.samples);
    ms.mean_seconds /= static_cast<double>(ms.samples);
    for (auto& [n, sc] : ms.by_input_points) sc = divided(sc, static_cast<double>(counts[m][n]));
  }
  return e;
}

namespace {
void score_json(std::ostream& js, const CompletionScore& s) {
  js << "\"cd_l1\": " << s.cd_l1 << ", \"cd_l2\": " << s.cd_l2 << ", \"fscore_1pct\": " << s.fscore
     << ", \"precision_1pct\": " << s.precision << ", \"recall_1pct\": " << s.recall;
}
}  // namespace

std::string write_completion_metrics(const std::string& path, const CompletionEvaluation& e,
                                     const CompletionHeader& h, const std::string& weights) {
  std::ofstream js(path);
  if (!js) return path + ": cannot write";
  js.precision(6);
  js << "{\n";
  for (const auto& [name, ms] : e.methods) {
    js << "  \"" << name << "\": {";
    score_json(js, ms.mean);
    js << ", \"points\": " << ms.mean_points << ", \"seconds\": " << ms.mean_seconds
       << ", \"by_input_points\": {";
    bool first = true;
    for (const auto& [n, sc] : ms.by_input_points) {
      js << (first ? "" : ", ") << "\"" << n << "\": {";
      score_json(js, sc);
      js << "}";
      first = false;
    }
    js << "}},\n";
  }
  js << "  \"test_set\": {\"objects\": " << e.objects << ", \"samples\": " << e.samples
     << ", \"split\": \"" << seg::split_name(static_cast<seg::Split>(h.split))
     << "\", \"seed\": " << h.seed << ", \"image_size\": " << h.height
     << ", \"camera_distance\": " << h.camera_distance << ", \"truth_points\": " << e.truth_points
     << ", \"frame\": \"normalised object frame: input bounding-box centre at 0, half-diagonal "
        "0.5\", \"cd_scale\": 1000, \"fscore_threshold\": \"1% of the ground truth's "
        "bounding-box diagonal\", \"weights\": \""
     << weights << "\"}\n}\n";
  return js ? "" : path + ": write failed";
}

std::string write_views_png(const std::string& path, const std::vector<CompletionSample>& samples,
                            std::size_t count, int splat, ObjectCompleter* completer) {
  count = std::min(count, samples.size());
  if (count == 0) return "";
  const int h = samples[0].truth.height, w = samples[0].truth.width, gap = 4, title = 18;
  const int views = ViewRig::kViews;
  std::vector<const char*> names = {"input projections"};
  if (completer) names.insert(names.end(), {"inpainted", "re-projected completion"});
  names.push_back("ground truth");
  const int groups = static_cast<int>(names.size());
  cv::Mat img(title + static_cast<int>(count) * (h + gap), groups * (views * (w + gap) + gap),
              CV_8UC3, cv::Scalar(40, 40, 40));
  for (int g = 0; g < groups; ++g)
    cv::putText(img, names[static_cast<std::size_t>(g)],
                cv::Point(g * (views * (w + gap) + gap) + gap, title - 5), cv::FONT_HERSHEY_SIMPLEX,
                0.45, cv::Scalar(230, 230, 230), 1, cv::LINE_AA);
  for (std::size_t k = 0; k < count; ++k) {
    const CompletionSample& s = samples[k];
    const ViewRig rig(s.truth.height, s.truth.width);
    const std::vector<Eigen::Vector3f> in_pts = input_points(s);
    const MultiView in = project_points(rig, in_pts, splat);
    std::vector<const MultiView*> group = {&in};
    MultiView reprojected;
    if (completer) {
      const std::size_t n = completer->complete_normalised(in_pts.data(), in_pts.size());
      reprojected = project_points(
          rig, std::vector<Eigen::Vector3f>(completer->points(), completer->points() + n), splat);
      group.push_back(&completer->output_views());
      group.push_back(&reprojected);
    }
    group.push_back(&s.truth);
    for (int g = 0; g < groups; ++g)
      for (int v = 0; v < views; ++v)
        for (int r = 0; r < h; ++r)
          for (int c = 0; c < w; ++c) {
            const Eigen::Vector3f e = group[static_cast<std::size_t>(g)]->at(v, r, c);
            cv::Vec3b& px =
                img.at<cv::Vec3b>(title + static_cast<int>(k) * (h + gap) + r,
                                  g * (views * (w + gap) + gap) + v * (w + gap) + gap + c);
            for (int a = 0; a < 3; ++a)  // RGB = xyz, OpenCV stores BGR
              px[2 - a] =
                  static_cast<unsigned char>(std::lround(std::clamp(e[a], 0.0f, 1.0f) * 255));
          }
  }
  return imageio::imwrite(path, img) ? "" : path + ": cannot write PNG";
}

}  // namespace echosight::completion
