tlsbim_library(common
  SOURCES
    src/e57_format.cpp
    src/e57_reader.cpp
    src/e57_writer.cpp
    src/clock.cpp
    src/error.cpp
    src/file_io.cpp
    src/yaml_map.cpp
    src/inclination.cpp
    src/json_fields.cpp
    src/log.cpp
    src/mesh.cpp
    src/pcd_io.cpp
    src/pcl_conversion.cpp
    src/point_file.cpp
    src/point_cloud.cpp
    src/pose.cpp
    src/pose_json.cpp
    src/progress.cpp
    src/surface_statistics.cpp
  DEPS Eigen3::Eigen spdlog::spdlog nlohmann_json::nlohmann_json Threads::Threads yaml-cpp
  PRIVATE_DEPS ${PCL_LIBRARIES} LibXml2::LibXml2)
# PCL's headers (and their Boost/Eigen warnings) stay private to the two .cpp files using them.
target_include_directories(tlsbim_common SYSTEM PRIVATE ${PCL_INCLUDE_DIRS})
target_compile_definitions(tlsbim_common PRIVATE ${PCL_DEFINITIONS})
