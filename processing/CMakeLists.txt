# The structure pipeline and the building model. OpenCV stays inside the .cpp files.
tlsbim_library(processing
  SOURCES
    src/brep.cpp
    src/columns.cpp
    src/fitting.cpp
    src/ifc_export.cpp
    src/model.cpp
    src/model_io.cpp
    src/openings.cpp
    src/regularise.cpp
    src/rooms.cpp
    src/slabs.cpp
    src/structure.cpp
    src/topview_walls.cpp
    src/wall_fit.cpp
  DEPS tlsbim::common
  PRIVATE_DEPS opencv_core opencv_imgproc)
target_include_directories(tlsbim_processing SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})
