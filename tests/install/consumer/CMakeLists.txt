# A CMake user of the installed railimpact package (tests/install/run.sh):
#   cmake -S tests/install/consumer -B <dir> -DCMAKE_PREFIX_PATH=<install prefix>
cmake_minimum_required(VERSION 3.25)
project(railimpact_consumer LANGUAGES C)
find_package(railimpact 0.1 REQUIRED)
add_executable(consumer ${CMAKE_CURRENT_SOURCE_DIR}/../consumer.c)
target_link_libraries(consumer PRIVATE railimpact::railimpact)
