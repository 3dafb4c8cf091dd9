# The job service (HTTP API, SQLite store, workers, executors) and the `boxdem` command line.
file(GLOB_RECURSE BOXDEM_SERVICE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
list(FILTER BOXDEM_SERVICE_SOURCES EXCLUDE REGEX "/cli/")
# The default Slurm batch script is deploy/slurm's, compiled in (the binary needs no repository).
set(BOXDEM_BATCH_TEMPLATE_FILE ${CMAKE_SOURCE_DIR}/deploy/slurm/boxdem-attempt.sbatch)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${BOXDEM_BATCH_TEMPLATE_FILE})
file(READ ${BOXDEM_BATCH_TEMPLATE_FILE} BOXDEM_BATCH_TEMPLATE)
configure_file(executor/batch_template.cpp.in ${CMAKE_CURRENT_BINARY_DIR}/batch_template.cpp @ONLY)
list(APPEND BOXDEM_SERVICE_SOURCES ${CMAKE_CURRENT_BINARY_DIR}/batch_template.cpp)
# The web page's assets, compiled in like the schemas.
file(GLOB BOXDEM_WEB_FILES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/web/*.html
     ${CMAKE_CURRENT_SOURCE_DIR}/web/*.js ${CMAKE_CURRENT_SOURCE_DIR}/web/*.css)
set(BOXDEM_WEB_GEN ${CMAKE_CURRENT_BINARY_DIR}/embedded_web.cpp)
add_custom_command(
  OUTPUT ${BOXDEM_WEB_GEN}
  COMMAND ${CMAKE_COMMAND} -DOUT=${BOXDEM_WEB_GEN} -DDIR=${CMAKE_CURRENT_SOURCE_DIR}/web
          "-DGLOBS=*.html|*.js|*.css" -DNS=boxdem::web -DHEADER=service/web/embedded.hpp
          -P ${CMAKE_SOURCE_DIR}/schemas/embed.cmake
  DEPENDS ${BOXDEM_WEB_FILES} ${CMAKE_SOURCE_DIR}/schemas/embed.cmake
  COMMENT "Embedding the web page"
  VERBATIM)
list(APPEND BOXDEM_SERVICE_SOURCES ${BOXDEM_WEB_GEN})
if(BOXDEM_SERVICE_SOURCES)
  add_library(boxdem_service STATIC ${BOXDEM_SERVICE_SOURCES})
  set(scope PUBLIC)
else()
  add_library(boxdem_service INTERFACE)
  set(scope INTERFACE)
endif()
target_include_directories(boxdem_service ${scope} ${CMAKE_SOURCE_DIR})
# sha256 of uploaded shapes (cpp-httplib already pulls in OpenSSL).
find_package(OpenSSL REQUIRED COMPONENTS Crypto)
target_link_libraries(boxdem_service ${scope} boxdem_solver SQLite::SQLite3 PkgConfig::CPPHTTPLIB
                                              OpenSSL::Crypto Threads::Threads)

file(GLOB BOXDEM_CLI_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/cli/*.cpp)
add_executable(boxdem ${BOXDEM_CLI_SOURCES})
# The command line's parser (Debian's libcli11-dev, header-only).
find_package(CLI11 CONFIG REQUIRED)
target_link_libraries(boxdem PRIVATE boxdem_service boxdem_solver CLI11::CLI11)
