# A tiny outside project: uses the installed intercept package, as a user would.
cmake_minimum_required(VERSION 3.25)
project(intercept_consumer LANGUAGES C CXX)
find_package(Intercept 0.1 REQUIRED)
add_executable(intercept_consumer main.cpp)
target_link_libraries(intercept_consumer PRIVATE intercept::prediction intercept::estimation
                                                 intercept::planning intercept::sim)
