# doggy_solvers: the solver interface, AffinePolicy, the solver registry, the shared rollout and
# warm start, the thesis' TLOC, TVLQR, Ipopt, NLopt and the firmware export.
add_library(doggy_solvers
  src/affine_policy.cpp
  src/solver.cpp
  src/solver_registry.cpp
  src/rollout.cpp
  src/warm_start.cpp
  src/policy_guard.cpp
  tloc/tloc.cpp
  tvlqr/tvlqr.cpp
  ipopt/multiple_shooting_nlp.cpp
  ipopt/ipopt_solver.cpp
  nlopt/nlopt_solver.cpp
  export/firmware_export.cpp)
add_library(doggy::solvers ALIAS doggy_solvers)
target_include_directories(doggy_solvers PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(doggy_solvers PUBLIC doggy::problems doggy::fw_core PRIVATE doggy::warnings)
# Ipopt stays an implementation detail: no public header includes it.
target_link_libraries(doggy_solvers PRIVATE PkgConfig::IPOPT)
# NLopt likewise: only solvers/nlopt/ includes <nlopt.hpp>.
target_link_libraries(doggy_solvers PRIVATE NLopt::nlopt)
