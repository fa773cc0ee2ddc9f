# Warning flags for doggy's own targets (never applied to third-party code).
add_library(doggy_warnings INTERFACE)
add_library(doggy::warnings ALIAS doggy_warnings)
target_compile_options(doggy_warnings INTERFACE
  -Wall -Wextra -Wpedantic -Wshadow -Wconversion -Wsign-conversion
  -Wnon-virtual-dtor -Wold-style-cast -Wcast-align -Woverloaded-virtual
  -Wnull-dereference -Wdouble-promotion -Wformat=2 -Wimplicit-fallthrough)
if(DOGGY_WARNINGS_AS_ERRORS)
  target_compile_options(doggy_warnings INTERFACE -Werror)
endif()

if(DOGGY_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=all)
  add_link_options(-fsanitize=address,undefined)
endif()
