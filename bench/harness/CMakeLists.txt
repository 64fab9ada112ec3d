# sensvla_bench_harness: the timed runs behind `sensvla bench policy`,
# `sensvla bench pillars` and the bench_policy / bench_lidar binaries
# (policy_bench: Policy::act end to end and by stage; pillar_bench: the
# lidar path against its naive reference), and the order statistics the
# benchmarks report with (stats.h). Model libraries only, so it
# builds in the model-only configuration too. Headers are included as
# "harness/<name>.h".
sensvla_library(sensvla_bench_harness TORCH SOURCES policy_bench.cpp pillar_bench.cpp
                DEPS sensvla_policy sensvla_lidar)
target_include_directories(sensvla_bench_harness PUBLIC ${CMAKE_SOURCE_DIR}/bench)
