# Scan registration (issue 4): multi-scale point-to-plane ICP, overlap graph, pose graph.
tlsbim_library(registration
  SOURCES
    src/kdtree.cpp
    src/voxel_grid.cpp
    src/normals.cpp
    src/icp.cpp
    src/overlap_graph.cpp
    src/pose_graph.cpp
    src/register_session.cpp
    src/poses_file.cpp
  DEPS tlsbim::common
  PRIVATE_DEPS Ceres::ceres)
