# CMake generated Testfile for 
# Source directory: /work/main
# Build directory: /work/main/build-h1
# 
# This file includes the relevant testing commands required for 
# testing this directory and lists subdirectories to be tested as well.
subdirs("model")
subdirs("solvers")
subdirs("experiments")
subdirs("tests")
