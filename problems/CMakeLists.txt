# doggy_problems: the batting task, its cost terms and hard constraints, the batting config file,
# task-set files and the random feasible tasks.
add_library(doggy_problems
  src/task.cpp
  src/cost_terms.cpp
  src/batting_problem.cpp
  src/task_set.cpp
  src/random_tasks.cpp)
add_library(doggy::problems ALIAS doggy_problems)
target_include_directories(doggy_problems PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(doggy_problems
  PUBLIC doggy::robot
  PRIVATE fmt::fmt doggy::warnings)  # YAML is read through doggy::robot's yaml_schema.hpp
target_compile_definitions(doggy_problems PRIVATE
  DOGGY_DEFAULT_BATTING_CONFIG_FILE="${CMAKE_CURRENT_SOURCE_DIR}/batting.yaml")
