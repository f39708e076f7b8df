# Every third-party library comes from Debian 12 packages (scripts/setup.sh installs them).
find_package(Threads REQUIRED)
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(spdlog REQUIRED)
find_package(nlohmann_json 3.11 REQUIRED)
find_package(yaml-cpp REQUIRED)
find_package(CLI11 REQUIRED)
find_package(embree 3 REQUIRED)
find_package(LibXml2 2.9 REQUIRED)  # the E57 reader's XML section (common/src/e57_reader.cpp)
find_package(SQLite3 REQUIRED)  # the FM database (fmdb/)
# PCL: only the components the project uses, to keep configure and link lean.
# Debian's VTK (pulled in by PCL io) refers to MPI::MPI_C without finding MPI itself.
find_package(MPI COMPONENTS C)
# kdtree search filters features registration: the PCL baselines in bench_registration.
find_package(PCL 1.13 REQUIRED COMPONENTS common io kdtree search filters features registration)
# Ceres: the registration pose graph on SE(3) (registration/src/pose_graph.cpp).
if(NOT TARGET Ceres::ceres)
  find_package(Ceres 2.1 REQUIRED)
endif()

# OpenCV: top-view images in processing/, error-map images in evaluation/ (drawn with
# imgproc; written with libpng and libjpeg: imgcodecs loads GDAL and GDCM into every process).
# imgcodecs: the tests read the images back.
find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc imgcodecs)
find_package(PNG 1.6 REQUIRED)
find_package(JPEG REQUIRED)

if(BUILD_TESTING)
  find_package(GTest REQUIRED)
  # umockdev (Debian: umockdev libumockdev-dev): the RFID reader's USB transport is tested
  # against a device it emulates (tests/devices_rfid.cmake). Not REQUIRED here so that the
  # rest builds without it; the tests then register a failing stand-in that says what is missing.
  find_package(PkgConfig QUIET)
  if(PkgConfig_FOUND)
    pkg_check_modules(TLSBIM_UMOCKDEV QUIET IMPORTED_TARGET umockdev-1.0>=0.16)
  endif()
  find_program(TLSBIM_UMOCKDEV_WRAPPER umockdev-wrapper)
endif()
if(TLSBIM_BUILD_BENCH)
  find_package(benchmark REQUIRED)
endif()
