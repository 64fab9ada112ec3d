# Tokenizer encode throughput in one run against Hugging Face tokenizers (Rust,
# pinned Python environment), the JS reference (node) and our own
# `sensvla tokenize` CLI, on the same text; tokenizer.json load time too.
add_executable(bench_tokenizer bench_tokenizer.cpp)
target_link_libraries(bench_tokenizer PRIVATE sensvla_text)
sensvla_warnings(bench_tokenizer)
