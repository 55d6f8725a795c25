// intercept: estimate, predict and intercept a thrown ball (see cli_app.cpp).

#include "cli_common.hpp"

int main(int argc, char** argv) { return intercept::cli::run(argc, argv); }
