// doggy: the command-line program. Everything but this file is in the doggy_experiments
// library, so tests run the same code in-process (cli.hpp).

#include <iostream>

#include "cli.hpp"

int main(int argc, char** argv) {
  return doggy::experiments::runDoggy(argc, argv, std::cout, std::cerr);
}
