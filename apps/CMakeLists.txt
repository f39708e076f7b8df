add_executable(tlsbim src/main.cpp src/huge_page_new.cpp src/demo.cpp src/scene_commands.cpp src/register_command.cpp src/model_command.cpp src/sim_command.cpp src/scan_command.cpp src/scan_localiser.cpp src/device_factory.cpp src/station_from_scene.cpp src/import_command.cpp src/fmdb_command.cpp src/furniture_stage.cpp src/export_stage.cpp)
target_link_libraries(tlsbim PRIVATE
  tlsbim::common tlsbim::devices tlsbim::scene tlsbim::simulators tlsbim::acquisition tlsbim::registration
  tlsbim::processing tlsbim::fmdb tlsbim::furniture tlsbim::evaluation CLI11::CLI11)
tlsbim_target_defaults(tlsbim)
