// echosight-accuracy: the reconstruction-accuracy benchmark (docs/accuracy.md).
//   echosight-accuracy --list
//   echosight-accuracy --scene NAME --out DIR [--quick]
//   echosight-accuracy --all --out DIR [--quick]      every table scene into DIR/NAME, + table.md
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>

#include "pipeline/cli/cli_app.h"
#include "pipeline/eval/accuracy_benchmark.h"

using namespace echosight;

namespace {

std::string exe_dir() {
  std::error_code ec;
  const auto p = std::filesystem::read_symlink("/proc/self/exe", ec);
  return ec ? std::string(".") : p.parent_path().string();
}

}  // namespace

int main(int argc, char** argv) {
  cli::App app{
      "echosight-accuracy: run a benchmark scene through echosightd and score the cloud "
      "against the simulator's ground truth (metrics.json + accuracy.png)"};
  bool list = false, quick = false, all = false;
  std::string scene, out, scenes_dir = ECHOSIGHT_SCENES_DIR, echosightd = exe_dir() + "/echosightd";
  double tau_mm = 2.0;
  std::vector<std::string> overrides;
  app.add_flag("--list", list, "print the scene names and what each is, then exit");
  app.add_option("--scene", scene, "scene to run (see --list)");
  app.add_flag("--all", all, "run every scene of the results table, each into OUT/NAME");
  app.add_option("--out", out, "output folder (created): metrics.json, accuracy.png, run/");
  app.add_flag("--quick", quick, "reduced-size scan (CI): shorter passes, one pass per kind");
  app.add_option("--scenes-dir", scenes_dir, "folder of the scene configs (NAME.toml)");
  app.add_option("--echosightd", echosightd, "the daemon to run (default: next to this tool)");
  app.add_option("--tau-mm", tau_mm,
                 "distance threshold of completeness / F-score (keys stay *_2mm)")
      ->check(cli::PositiveNumber);
  app.add_option("--set", overrides,
                 "override a config key after the scene file: section.key=value (TOML value), "
                 "repeatable; for tuning runs");
  ECHOSIGHT_CLI_PARSE(app, argc, argv);

  if (list) {
    for (const AccuracyScene& s : accuracy_scenes())
      std::printf("%-24s %s%s\n", s.name.c_str(), s.description.c_str(),
                  s.in_table ? "" : " [tuning only, not in the table]");
    return 0;
  }
  if (out.empty() || (scene.empty() && !all)) {
    std::fprintf(stderr,
                 "echosight-accuracy: give --scene NAME (or --all) and --out DIR; "
                 "--list names the scenes\n");
    return 2;
  }
  std::vector<const AccuracyScene*> todo;
  if (all) {
    for (const AccuracyScene& s : accuracy_scenes())
      if (s.in_table) todo.push_back(&s);
  } else {
    const AccuracyScene* s = find_accuracy_scene(scene);
    if (!s) {
      std::fprintf(stderr, "echosight-accuracy: unknown scene '%s' (--list names them)\n",
                   scene.c_str());
      return 2;
    }
    todo.push_back(s);
  }
  std::string table =
      "| scene | mean mm | p95 mm | completeness % @2mm | Chamfer-L1 mm | F @2mm | outliers % >5mm "
      "| points |\n"
      "| --- | --- | --- | --- | --- | --- | --- | --- |\n";
  for (const AccuracyScene* s : todo) {
    AccuracyRunOptions o;
    o.out_dir = all ? out + "/" + s->name : out;
    o.scenes_dir = scenes_dir;
    o.echosightd = echosightd;
    o.quick = quick;
    o.tau_m = tau_mm * 1e-3;
    o.overrides = overrides;
    try {
      const AccuracyRun r = run_accuracy_scene(*s, o);
      const AccuracyMetrics& m = r.report.all;
      std::printf(
          "%s: mean %.3f mm, p95 %.3f mm, completeness %.1f %%, Chamfer-L1 %.3f mm, "
          "F %.3f, outliers %.2f %% > 5 mm (%llu points, daemon %.1f s) -> %s, %s\n",
          s->name.c_str(), m.accuracy_mean_mm, m.accuracy_p95_mm, 100 * m.completeness_tau,
          m.chamfer_l1_mm, m.fscore_tau, 100 * m.outliers,
          static_cast<unsigned long long>(m.cloud_points), r.daemon_wall_s, r.metrics_path.c_str(),
          r.figure_path.c_str());
      for (const auto& [g, gm] : r.report.groups)
        std::printf(
            "  %-10s mean %.3f mm, p95 %.3f mm, completeness %.1f %%, F %.3f, outliers %.2f %%\n",
            g.c_str(), gm.accuracy_mean_mm, gm.accuracy_p95_mm, 100 * gm.completeness_tau,
            gm.fscore_tau, 100 * gm.outliers);
      char row[256];
      std::snprintf(row, sizeof row, "| %s | %.3f | %.3f | %.1f | %.3f | %.3f | %.2f | %llu |\n",
                    s->name.c_str(), m.accuracy_mean_mm, m.accuracy_p95_mm,
                    100 * m.completeness_tau, m.chamfer_l1_mm, m.fscore_tau, 100 * m.outliers,
                    static_cast<unsigned long long>(m.cloud_points));
      table += row;
    } catch (const std::exception& e) {
      std::fprintf(stderr, "echosight-accuracy: %s: %s\n", s->name.c_str(), e.what());
      return 1;
    }
  }
  if (all) {
    std::ofstream(out + "/table.md") << table;
    std::fputs(table.c_str(), stdout);
  }
  return 0;
}
