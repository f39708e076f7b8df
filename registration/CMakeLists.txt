# Scan registration (issue 4): multi-scale point-to-plane ICP, overlap graph, pose graph.
tlsbim_library(registration
  SOURCES
    src/kdtree.cpp
    src/scan_conditioning.cpp
    src/mixed_pixels.cpp
    src/voxel_grid.cpp
    src/normals.cpp
    src/icp.cpp
    src/global_match.cpp
    src/data_thresholds.cpp
    src/overlap_graph.cpp
    src/pose_graph.cpp
    src/register_session.cpp
    src/merge.cpp
    src/poses_file.cpp
  DEPS tlsbim::common
  PRIVATE_DEPS Ceres::ceres ${PCL_LIBRARIES})
# PCL (FPFH features for the global match) stays inside global_match.cpp.
target_include_directories(tlsbim_registration SYSTEM PRIVATE ${PCL_INCLUDE_DIRS})
target_compile_definitions(tlsbim_registration PRIVATE ${PCL_DEFINITIONS})
