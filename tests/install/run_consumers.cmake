# ctest InstallConsumer: install the build tree into a fresh temporary prefix,
# then configure, build and run one downstream project per exported target
# (tests/install/<target>/) against it, and check what each one prints.
#
#   cmake -DBUILD_DIR=... -DCONSUMER_DIR=... -DCXX_COMPILER=... [-DCONFIG=...]
#         [-DCXX_LAUNCHER=...] [-DCXX_FLAGS=...] [-DEXE_LINKER_FLAGS=...]
#         [-DPREFIX_PATH=...] -P run_consumers.cmake
#
# The consumers get the main build's compiler, launcher, build type and flags
# (so a sanitizer build links them with the same -fsanitize flags). The
# temporary folder is unique per run (mktemp) and removed at the end, also on
# failure unless SWITCHTUNE_KEEP_INSTALL_TEST is set in the environment.
cmake_minimum_required(VERSION 3.25)

foreach(v BUILD_DIR CONSUMER_DIR CXX_COMPILER)
  if(NOT DEFINED ${v} OR "${${v}}" STREQUAL "")
    message(FATAL_ERROR "run_consumers.cmake: -D${v}=... is required")
  endif()
endforeach()

execute_process(COMMAND mktemp -d "${BUILD_DIR}/install-test.XXXXXX"
  OUTPUT_VARIABLE tmp OUTPUT_STRIP_TRAILING_WHITESPACE RESULT_VARIABLE rc)
if(NOT rc EQUAL 0 OR NOT IS_DIRECTORY "${tmp}")
  message(FATAL_ERROR "cannot create a temporary folder under ${BUILD_DIR}")
endif()
set(prefix "${tmp}/prefix")

macro(fail what log)
  message("---- ${what} failed; its output:\n${log}")
  if(NOT DEFINED ENV{SWITCHTUNE_KEEP_INSTALL_TEST})
    file(REMOVE_RECURSE "${tmp}")
  else()
    message("kept ${tmp}")
  endif()
  message(FATAL_ERROR "InstallConsumer: ${what} failed")
endmacro()

# Run a command; on failure print its output and fail.
macro(run what)
  execute_process(COMMAND ${ARGN} RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE out)
  if(NOT rc EQUAL 0)
    fail("${what} (exit ${rc})" "${out}")
  endif()
endmacro()

if(CONFIG)
  set(config_arg --config "${CONFIG}")
endif()
run("cmake --install" "${CMAKE_COMMAND}" --install "${BUILD_DIR}" --prefix "${prefix}" ${config_arg})

set(scenario "${prefix}/share/switchtune/scenarios/paper.yaml")
if(NOT EXISTS "${scenario}")
  fail("install" "no ${scenario}")
endif()

set(common_args
  -DCMAKE_BUILD_TYPE=${CONFIG}
  -DCMAKE_CXX_COMPILER=${CXX_COMPILER}
  "-DCMAKE_CXX_FLAGS=${CXX_FLAGS}"
  "-DCMAKE_EXE_LINKER_FLAGS=${EXE_LINKER_FLAGS}"
  "-DCMAKE_PREFIX_PATH=${prefix};${PREFIX_PATH}"
  # Only the installed prefix may provide switchtune: no package registries.
  -DCMAKE_FIND_USE_PACKAGE_REGISTRY=OFF
  -DCMAKE_FIND_USE_SYSTEM_PACKAGE_REGISTRY=OFF)
if(CXX_LAUNCHER)
  list(APPEND common_args "-DCMAKE_CXX_COMPILER_LAUNCHER=${CXX_LAUNCHER}")
endif()

# What each consumer must print (one regular expression per line). core and io
# are the same paper run, once from the core's defaults and once from the
# installed paper.yaml: their numbers are compared below, too.
set(expect_core "^gamma 5 e_rms_settled [0-9.e-]+ [0-9.e-]+ switches 4\ngamma 10 e_rms_settled [0-9.e-]+ [0-9.e-]+ switches 4\ngamma 20 e_rms_settled [0-9.e-]+ [0-9.e-]+ switches 4\n$")
set(expect_io "${expect_core}")
set(expect_verification "^verdict VIOLATED switches 4 simulations 1 violated [a-z_ ]+\n$")
set(expect_tuning "^space 5 mid gamma 10\nfront 0 1 3 knee 1 hypervolume 0.7281\n$")

string(TIMESTAMP t0 "%s")
# COMPONENTS core must need none of the other layers' dependencies.
set(args_core)
foreach(pkg yaml-cpp nlohmann_json NLopt Ceres Pagmo)
  list(APPEND args_core -DCMAKE_DISABLE_FIND_PACKAGE_${pkg}=ON)
endforeach()

foreach(target core io verification tuning)
  set(bin "${tmp}/build-${target}")
  run("configure the ${target} consumer" "${CMAKE_COMMAND}" -S "${CONSUMER_DIR}/${target}" -B "${bin}" ${common_args} ${args_${target}})
  file(STRINGS "${bin}/CMakeCache.txt" found REGEX "^switchtune_DIR:")
  if(NOT found MATCHES "=${prefix}/")
    fail("finding switchtune in ${prefix} for ${target}" "${found}")
  endif()
  run("build the ${target} consumer" "${CMAKE_COMMAND}" --build "${bin}" ${config_arg})
  execute_process(COMMAND "${bin}/consumer" RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
  if(NOT rc EQUAL 0)
    fail("run the ${target} consumer (exit ${rc})" "${out}${err}")
  endif()
  if(NOT out MATCHES "${expect_${target}}")
    fail("the ${target} consumer's output check" "expected (regex):\n${expect_${target}}\ngot:\n${out}${err}")
  endif()
  string(TIMESTAMP t "%s")
  math(EXPR dt "${t} - ${t0}")
  message("${target}: ok (${dt} s since the install)\n${out}")
  set(out_${target} "${out}")
endforeach()

if(NOT out_core STREQUAL out_io)
  fail("core (defaults) vs io (installed paper.yaml)" "core:\n${out_core}io:\n${out_io}")
endif()

file(REMOVE_RECURSE "${tmp}")
message("InstallConsumer: core, io, verification and tuning consumers built and ran against ${prefix}")
