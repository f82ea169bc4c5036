#pragma once
// The run's output settings ([output] in the config, docs/config.md), owned here and filled by
// config/ from TOML. Params-only (cmake/layers.txt, layer params).
namespace echosight {

struct OutputParams {
  // Every this many seconds the whole map is written to --out atomically (cloud.ply,
  // cloud.pcd, map.ply; checkpoint_writer.h); 0: no checkpoints, the files come at the end.
  double checkpoint_s = 10.0;
};

}  // namespace echosight
