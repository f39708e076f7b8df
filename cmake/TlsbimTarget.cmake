# tlsbim_target_defaults(<target>): the standard and warnings every project target uses.
# -Werror applies to project code only; third-party headers come in as SYSTEM includes.
function(tlsbim_target_defaults target)
  target_compile_features(${target} PUBLIC cxx_std_20)
  set_target_properties(${target} PROPERTIES CXX_EXTENSIONS OFF)
  target_compile_options(${target} PRIVATE
    -Wall -Wextra -Wconversion -Wsign-conversion -Wshadow -Wnon-virtual-dtor -Werror
    # GCC 12 reports false -Wrestrict on std::string concatenation at -O3 (GCC bug 105329).
    $<$<CXX_COMPILER_ID:GNU>:-Wno-restrict>
    # Under ASan GCC 12 reports a false -Wmaybe-uninitialized inside <regex> (scene_loader.cpp).
    $<$<AND:$<BOOL:${TLSBIM_SANITIZE}>,$<CXX_COMPILER_ID:GNU>>:-Wno-maybe-uninitialized>)
endfunction()

# tlsbim_library(<name> SOURCES ... DEPS ... PRIVATE_DEPS ...): one library per folder,
# public headers under <folder>/include/tlsbim/<name>/.
function(tlsbim_library name)
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPS;PRIVATE_DEPS" ${ARGN})
  add_library(tlsbim_${name} STATIC ${ARG_SOURCES})
  add_library(tlsbim::${name} ALIAS tlsbim_${name})
  target_include_directories(tlsbim_${name} PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
  target_link_libraries(tlsbim_${name} PUBLIC ${ARG_DEPS} PRIVATE ${ARG_PRIVATE_DEPS})
  tlsbim_target_defaults(tlsbim_${name})
endfunction()

# tlsbim_stage(<name> DEPS ...): a folder whose stage has no code yet. An INTERFACE target
# so that the dependency graph is declared and checked before the first source lands.
function(tlsbim_stage name)
  cmake_parse_arguments(ARG "" "" "DEPS" ${ARGN})
  add_library(tlsbim_${name} INTERFACE)
  add_library(tlsbim::${name} ALIAS tlsbim_${name})
  target_link_libraries(tlsbim_${name} INTERFACE ${ARG_DEPS})
endfunction()
