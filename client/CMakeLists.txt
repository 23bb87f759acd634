# walkgen-client as a CMake package: the static library (built here with cargo, or a prebuilt
# one given as WALKGEN_CLIENT_LIBRARY), include/walkgen.h and include/walkgen.hpp, exported as
# the target walkgen-client::walkgen-client, for add_subdirectory(client) or, after
# `cmake --install`, find_package(walkgen-client).
# SPDX-License-Identifier: MIT OR Apache-2.0
cmake_minimum_required(VERSION 3.16)
project(walkgen-client VERSION 0.1.0 LANGUAGES C CXX)

include(GNUInstallDirs)
include(CMakePackageConfigHelpers)
find_package(Threads REQUIRED)

set(WALKGEN_CLIENT_LIBRARY "" CACHE FILEPATH
    "A prebuilt libwalkgen_client.a (empty: build it here with cargo)")
set(WALKGEN_CARGO_PROFILE "release" CACHE STRING "cargo profile of the library build")
set(WALKGEN_CARGO_TARGET_DIR "${CMAKE_CURRENT_BINARY_DIR}/cargo" CACHE PATH
    "cargo's target directory for the library build (the workspace's reuses its artifacts)")

if(WALKGEN_CLIENT_LIBRARY)
    set(walkgen_client_archive "${WALKGEN_CLIENT_LIBRARY}")
    add_custom_target(walkgen-client-build)
else()
    find_program(CARGO cargo)
    if(NOT CARGO)
        message(FATAL_ERROR "walkgen-client: cargo not found; install a Rust toolchain, or set "
                            "WALKGEN_CLIENT_LIBRARY to a prebuilt libwalkgen_client.a")
    endif()
    set(walkgen_cargo_target "${WALKGEN_CARGO_TARGET_DIR}")
    if(WALKGEN_CARGO_PROFILE STREQUAL "dev")
        set(walkgen_profile_dir debug)
    else()
        set(walkgen_profile_dir "${WALKGEN_CARGO_PROFILE}")
    endif()
    set(walkgen_client_archive "${walkgen_cargo_target}/${walkgen_profile_dir}/libwalkgen_client.a")
    # cargo knows when the library is up to date: run it at every build.
    add_custom_target(walkgen-client-build ALL
        COMMAND ${CMAKE_COMMAND} -E env CARGO_TARGET_DIR=${walkgen_cargo_target}
                ${CARGO} build --profile ${WALKGEN_CARGO_PROFILE} -p walkgen-client --lib
        WORKING_DIRECTORY "${CMAKE_CURRENT_SOURCE_DIR}"
        BYPRODUCTS "${walkgen_client_archive}"
        USES_TERMINAL
        COMMENT "cargo build -p walkgen-client")
endif()

# What a Rust static library needs from the system (`--print native-static-libs`).
set(walkgen_client_system_libs Threads::Threads ${CMAKE_DL_LIBS} m rt util)

add_library(walkgen-client::walkgen-client STATIC IMPORTED GLOBAL)
set_target_properties(walkgen-client::walkgen-client PROPERTIES
    IMPORTED_LOCATION "${walkgen_client_archive}"
    INTERFACE_INCLUDE_DIRECTORIES "${CMAKE_CURRENT_SOURCE_DIR}/include"
    INTERFACE_LINK_LIBRARIES "${walkgen_client_system_libs}")
add_dependencies(walkgen-client::walkgen-client walkgen-client-build)

# The install tree: the archive, the headers and a package configuration.
install(FILES "${walkgen_client_archive}" DESTINATION "${CMAKE_INSTALL_LIBDIR}")
install(FILES include/walkgen.h include/walkgen.hpp DESTINATION "${CMAKE_INSTALL_INCLUDEDIR}")
set(WALKGEN_CLIENT_CMAKE_DIR "${CMAKE_INSTALL_LIBDIR}/cmake/walkgen-client")
configure_package_config_file(cmake/walkgen-clientConfig.cmake.in
    "${CMAKE_CURRENT_BINARY_DIR}/walkgen-clientConfig.cmake"
    INSTALL_DESTINATION "${WALKGEN_CLIENT_CMAKE_DIR}"
    PATH_VARS CMAKE_INSTALL_LIBDIR CMAKE_INSTALL_INCLUDEDIR)
write_basic_package_version_file("${CMAKE_CURRENT_BINARY_DIR}/walkgen-clientConfigVersion.cmake"
    COMPATIBILITY SameMinorVersion)
install(FILES "${CMAKE_CURRENT_BINARY_DIR}/walkgen-clientConfig.cmake"
              "${CMAKE_CURRENT_BINARY_DIR}/walkgen-clientConfigVersion.cmake"
        DESTINATION "${WALKGEN_CLIENT_CMAKE_DIR}")
