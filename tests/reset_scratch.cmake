# Empties the tests' scratch directory (their TMPDIR) when a ctest run starts: run with
# -DDIR=<dir>. What a failed test left there stays until the next run.
if(NOT DIR)
  message(FATAL_ERROR "reset_scratch.cmake: DIR is not set")
endif()
file(REMOVE_RECURSE "${DIR}")
file(MAKE_DIRECTORY "${DIR}")
