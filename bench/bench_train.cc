// Training benchmark: the 2,916 templates of one LM-O model (render / features / hashing) and
// the template DB's save and load times.
//
//   bench_train [MODELS_DIR] [--objects 1,5,...] [--db-objects all|N]
//
// MODELS_DIR defaults to ../shared/data/lmo/models (relative to the working directory).
// With --db-objects all, every object of the folder is trained as well and the DB of all of
// them is saved and loaded (the 8-object load target).
#include <omp.h>

#include <cstdio>
#include <ctime>
#include <filesystem>
#include <string>

#include "bench_cli.h"
#include "core/progress.h"
#include "io/io.h"
#include "templatedb/templatedb.h"

using namespace cascade;
namespace fs = std::filesystem;

int main(int argc, char** argv) {
  fs::path models_dir = "../shared/data/lmo/models";
  std::vector<int> ids = {1};
  bool all_objects = false;
  std::string db_objects = "1";
  CLI::App app{"Training benchmark: templates of LM-O models, template DB save and load."};
  bench::ShowDefaults(&app);
  app.add_option("models", models_dir, "BOP models folder");
  app.add_option("--objects", ids, "object ids to train one by one")->delimiter(',');
  app.add_option("--db-objects", db_objects, "all: train and save the DB of every object too");
  if (const int code = bench::ParseFlags(&app, argc, argv); code >= 0) return code;
  all_objects = db_objects == "all";
  if (!fs::exists(models_dir)) {
    std::fprintf(stderr, "bench_train: models folder %s not found\n", models_dir.c_str());
    return 2;
  }
  try {
    Camera camera = Camera::KinectV1();
    if (fs::exists(models_dir.parent_path() / "camera.json")) {
      camera = ReadCameraJson(models_dir.parent_path() / "camera.json");
    }
    std::printf("bench_train: %d OpenMP threads, models %s\n", omp_get_max_threads(),
                models_dir.c_str());
    const TrainingOptions training;
    const HashingOptions hashing;
    Timer load;
    const std::vector<ObjectModel> models = LoadObjectModels(models_dir, ids);
    std::printf("loaded %zu model(s) in %.2f s\n", models.size(), load.ElapsedMs() / 1000);
    for (const ObjectModel& m : models) {
      TrainReport report;
      Timer total;
      const TemplateDb db = TrainTemplateDb({m}, camera, training, hashing, {}, &report);
      const double total_s = total.ElapsedMs() / 1000;
      std::printf(
          "obj %d (%zu vertices, %zu faces, diameter %.1f mm, Z_t %.1f mm): %zu templates "
          "in %.2f s  [render %.2f s, features %.2f s, hashing %.2f s]  (target <= 60 s)\n",
          m.id, m.mesh.vertices.size(), m.mesh.triangles.size(), m.diameter, db.objects[0].z_t,
          db.templates.size(), total_s, report.render_ms / 1000, report.features_ms / 1000,
          report.hashing_ms / 1000);
      std::printf("  hashing: %s\n", report.hashing.Summary().c_str());
      const fs::path path = fs::temp_directory_path() / "bench_train_1obj.tdb";
      Timer save;
      SaveTemplateDb(path, db);
      const double save_s = save.ElapsedMs() / 1000;
      const std::clock_t cpu = std::clock();
      Timer load_db;
      const TemplateDb loaded = LoadTemplateDb(path);
      std::printf("  DB of 1 object: %.1f MB, save %.3f s, load %.3f s wall / %.3f s CPU\n",
                  fs::file_size(path) / 1e6, save_s, load_db.ElapsedMs() / 1000,
                  static_cast<double>(std::clock() - cpu) / CLOCKS_PER_SEC);
      fs::remove(path);
    }
    if (all_objects) {
      const std::vector<ObjectModel> all = LoadObjectModels(models_dir);
      TrainReport report;
      Timer total;
      const TemplateDb db = TrainTemplateDb(all, camera, training, hashing, {}, &report);
      std::printf(
          "%zu objects: %zu templates in %.1f s [render %.1f s, features %.1f s, hashing "
          "%.1f s]\n  hashing: %s\n",
          all.size(), db.templates.size(), total.ElapsedMs() / 1000, report.render_ms / 1000,
          report.features_ms / 1000, report.hashing_ms / 1000, report.hashing.Summary().c_str());
      const fs::path path = fs::temp_directory_path() / "bench_train_all.tdb";
      Timer save;
      SaveTemplateDb(path, db);
      const double save_s = save.ElapsedMs() / 1000;
      for (int run = 0; run < 2; ++run) {
        for (bool masks : {true, false}) {
          const std::clock_t cpu = std::clock();
          Timer load_db;
          const TemplateDb loaded = LoadTemplateDb(path, masks);
          std::printf(
              "  DB of %zu objects: %.1f MB, save %.2f s, load %.3f s wall / %.3f s CPU "
              "(%s masks, run %d; target <= 2 s)\n",
              all.size(), fs::file_size(path) / 1e6, save_s, load_db.ElapsedMs() / 1000,
              static_cast<double>(std::clock() - cpu) / CLOCKS_PER_SEC, masks ? "with" : "without",
              run + 1);
        }
      }
      fs::remove(path);
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "bench_train: %s\n", e.what());
    return 1;
  }
  return 0;
}
