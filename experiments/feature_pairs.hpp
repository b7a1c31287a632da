#pragma once
// sm_experiment's feature-pair experiments (the paper's Table 3): declared pairs of meshes, each
// mapped, its features matched and B's map re-optimized in every declared guided mode; and the
// merge of their records into a table beside the paper's figures.
//
//   sm_experiment pairs FILE.json [--out DIR] [--skip-existing] [--check]
//   sm_experiment merge-pairs DIR... --csv OUT.csv [--md OUT.md]
//
// A pairs declaration (experiments/tables/table3.json) has the fields (no others are accepted):
//   name, description   as for the mesh matrices
//   data_dir            folder of the mesh files (default ../shared/data/meshes)
//   pairs               [{"a": FILE, "b": FILE, "a_target_vertices": N, "b_target_vertices": N,
//                         "name": "Model1/Model2", "paper": {"FP": .., "F": .., "C": .., "iterations": ..,
//                         "time_s": ..}}]  (target_vertices: decimated to that |V|, as for meshes)
//   modes               rotation | paper | elastic (default all three)
//   repeats             runs of each (pair, mode) (default 1)
//   time_limit_s        per-solve wall-clock limit (default 0: none)
//   max_iterations      per-solve iteration limit (default: the library's)
//   edge_band           paper mode's relative band of the edge rows (default the library's)
// Records: DIR/<name>/<pair>__<mode>__r<k>.json with "kind": "feature_pair".
namespace sm {

int run_feature_pairs(int argc, char** argv);
int merge_feature_pairs(int argc, char** argv);

}  // namespace sm
