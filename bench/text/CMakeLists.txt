# Tokenizer encode throughput against the JS reference (node), same text, same run.
add_executable(bench_tokenizer bench_tokenizer.cpp)
target_link_libraries(bench_tokenizer PRIVATE sensvla_text)
sensvla_warnings(bench_tokenizer)
