cascade_add_library(core
  SOURCES binary_io.cc camera.cc errors.cc frame.cc image_ops.cc mesh.cc object_model.cc progress.cc rigid3.cc
  DEPS Eigen3::Eigen ${OpenCV_LIBS} OpenMP::OpenMP_CXX)
target_include_directories(cascade_core SYSTEM PUBLIC ${OpenCV_INCLUDE_DIRS})
