#include "cli.h"

int main(int argc, char** argv) { return sculpt::run_cli(argc, argv); }
