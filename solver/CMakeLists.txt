# The solver library: everything under solver/ but nothing of HTTP or SQLite.
file(GLOB_RECURSE BOXDEM_SOLVER_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(boxdem_solver STATIC ${BOXDEM_SOLVER_SOURCES})
target_include_directories(boxdem_solver PUBLIC ${CMAKE_SOURCE_DIR})
target_link_libraries(boxdem_solver PUBLIC Eigen3::Eigen nlohmann_json::nlohmann_json OpenMP::OpenMP_CXX
                                           hdf5::hdf5 boxdem_schemas)
# Only version.cpp sees the version strings: were they on the whole library, every commit (a new
# `git describe`) would recompile everything. The git description is regenerated at every build.
set(BOXDEM_GIT_VERSION_HEADER ${CMAKE_BINARY_DIR}/generated/boxdem_git_version.hpp)
add_custom_target(boxdem_git_version
  COMMAND ${CMAKE_COMMAND} -DSOURCE_DIR=${CMAKE_SOURCE_DIR} -DOUTPUT=${BOXDEM_GIT_VERSION_HEADER}
          -P ${CMAKE_SOURCE_DIR}/cmake/git_version.cmake
  BYPRODUCTS ${BOXDEM_GIT_VERSION_HEADER}
  COMMENT "git describe for the code version")
add_dependencies(boxdem_solver boxdem_git_version)
set_source_files_properties(${CMAKE_CURRENT_SOURCE_DIR}/core/version.cpp PROPERTIES
  COMPILE_DEFINITIONS "BOXDEM_VERSION=\"${PROJECT_VERSION}\""
  INCLUDE_DIRECTORIES ${CMAKE_BINARY_DIR}/generated
  OBJECT_DEPENDS ${BOXDEM_GIT_VERSION_HEADER})
# The bond loop of world.cpp is one large function once the bond laws are inlined into it, and
# GCC's default growth limits then leave the laws' small Eigen expressions as calls, with their
# operands through the stack: raising them cut the pad's step by 18 % (bench_pad, in-cache pad,
# same results to the bit). Compile time of world.cpp barely changes.
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
  set_source_files_properties(model/world.cpp PROPERTIES COMPILE_OPTIONS
    "--param=large-function-growth=1000;--param=inline-unit-growth=200")
endif()
# The batched kernels need sqrt without errno to vectorise; errno is all the flag drops
# (the results are the same IEEE square roots).
set_source_files_properties(laws/bond_batch.cpp PROPERTIES COMPILE_OPTIONS "-fno-math-errno")
# The Hertz lanes choose between both sides of the law's branches (compares and a division), and
# GCC if-converts them only when it may assume that no floating-point operation traps (none is
# enabled here). Neither flag allows a transformation that changes a value: the tests compare the
# lanes with the one-pair law bit for bit.
set_source_files_properties(laws/hertz_batch.cpp PROPERTIES COMPILE_OPTIONS
  "-fno-math-errno;-fno-trapping-math")
