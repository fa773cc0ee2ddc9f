# Every dependency is a Debian 12 package (scripts/install-deps.sh installs them).
# Each is required: a missing one stops configuration with the package to install.

function(doggy_require_found found_var what debian_package)
  if(NOT ${found_var})
    message(FATAL_ERROR
      "doggy: ${what} was not found. Install the Debian package '${debian_package}' "
      "(or run scripts/install-deps.sh, which installs every dependency).")
  endif()
endfunction()

find_package(PkgConfig QUIET)
doggy_require_found(PkgConfig_FOUND "pkg-config" "pkg-config")

# --- the six named libraries -------------------------------------------------
find_package(Eigen3 3.4 QUIET NO_MODULE)
doggy_require_found(Eigen3_FOUND "Eigen 3.4" "libeigen3-dev")

find_package(SUNDIALS 6 QUIET CONFIG)
doggy_require_found(SUNDIALS_FOUND "SUNDIALS (CVODE)" "libsundials-dev")

pkg_check_modules(IPOPT QUIET IMPORTED_TARGET ipopt)
doggy_require_found(IPOPT_FOUND "Ipopt" "coinor-libipopt-dev")

find_package(NLopt QUIET CONFIG)
doggy_require_found(NLopt_FOUND "NLopt" "libnlopt-cxx-dev")

find_package(Ceres QUIET CONFIG)
doggy_require_found(Ceres_FOUND "Ceres Solver" "libceres-dev")

find_package(OpenCV QUIET COMPONENTS core imgproc imgcodecs calib3d videoio)
doggy_require_found(OpenCV_FOUND "OpenCV (core, imgproc, imgcodecs, calib3d, videoio)" "libopencv-dev")

# --- application libraries ---------------------------------------------------
find_package(yaml-cpp QUIET CONFIG)
doggy_require_found(yaml-cpp_FOUND "yaml-cpp" "libyaml-cpp-dev")

find_package(CLI11 QUIET CONFIG)
doggy_require_found(CLI11_FOUND "CLI11" "libcli11-dev")

find_package(fmt QUIET CONFIG)
doggy_require_found(fmt_FOUND "fmt" "libfmt-dev")

find_package(spdlog QUIET CONFIG)
doggy_require_found(spdlog_FOUND "spdlog" "libspdlog-dev")

find_package(nlohmann_json 3 QUIET CONFIG)
doggy_require_found(nlohmann_json_FOUND "nlohmann-json" "nlohmann-json3-dev")

find_package(SQLite3 QUIET)
doggy_require_found(SQLite3_FOUND "SQLite 3" "libsqlite3-dev")

# --- sound (robot/sound) ------------------------------------------------------
pkg_check_modules(FFTW3 QUIET IMPORTED_TARGET fftw3)
doggy_require_found(FFTW3_FOUND "FFTW3 (double precision)" "libfftw3-dev")

pkg_check_modules(SNDFILE QUIET IMPORTED_TARGET sndfile)
doggy_require_found(SNDFILE_FOUND "libsndfile" "libsndfile1-dev")

find_program(DOGGY_GNUPLOT gnuplot)
if(NOT DOGGY_GNUPLOT)
  message(FATAL_ERROR "doggy: gnuplot was not found (plots are drawn with it). "
                      "Install the Debian package 'gnuplot-nox' (or run scripts/install-deps.sh).")
endif()

if(DOGGY_BUILD_TESTS)
  find_package(GTest QUIET CONFIG)
  doggy_require_found(GTest_FOUND "GoogleTest" "libgtest-dev")
endif()
if(DOGGY_BUILD_BENCHMARKS)
  find_package(benchmark QUIET CONFIG)
  doggy_require_found(benchmark_FOUND "Google Benchmark" "libbenchmark-dev")
endif()

message(STATUS "doggy: Eigen ${Eigen3_VERSION}, SUNDIALS ${SUNDIALS_VERSION}, Ipopt ${IPOPT_VERSION}, "
               "NLopt ${NLopt_VERSION}, Ceres ${Ceres_VERSION}, OpenCV ${OpenCV_VERSION}")
