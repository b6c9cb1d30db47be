// Fuzz target: the JSON files of a BOP scene (scene_camera.json, scene_gt.json,
// scene_gt_info.json) and test_targets_bop19.json, joined by the part separator; an empty part
// is a missing file.
#include "../fuzz_util.h"
#include "io/io.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace cascade;
  const auto parts = fuzz::SplitParts(data, size, 4);
  const fuzz::fs::path root = fuzz::ScratchDir() / "bop";
  const fuzz::fs::path scene = root / "test" / "000001";
  std::error_code ec;
  fuzz::fs::remove_all(root, ec);
  fuzz::fs::create_directories(scene, ec);
  const char* names[] = {"scene_camera.json", "scene_gt.json", "scene_gt_info.json"};
  for (int i = 0; i < 3; ++i)
    if (!parts[i].empty()) fuzz::WriteBytes(scene / names[i], parts[i]);
  fuzz::Expect([&] {
    const BopDataset dataset(root);
    const SceneData s = dataset.ReadScene(1);
    (void)s;
  });
  if (!parts[3].empty()) {
    fuzz::WriteBytes(root / "test_targets_bop19.json", parts[3]);
    fuzz::Expect([&] {
      const auto targets = ReadTargets(root / "test_targets_bop19.json");
      (void)targets;
    });
  }
  return 0;
}
