# sensvla_text: the Qwen3 byte-level BPE tokenizer and the VLA prompt builder.
# Torch-free on purpose: the CLI, the data tools and the tests tokenise without
# pulling LibTorch headers into these translation units.
find_package(PkgConfig QUIET)
if(PkgConfig_FOUND)
  pkg_check_modules(SENSVLA_PCRE2 QUIET IMPORTED_TARGET libpcre2-8)
  pkg_check_modules(SENSVLA_UTF8PROC QUIET IMPORTED_TARGET libutf8proc)
endif()

# pkg-config first (Debian ships .pc files for both); a plain library search
# covers installs without them.
if(TARGET PkgConfig::SENSVLA_PCRE2)
  set(SENSVLA_PCRE2_LIB PkgConfig::SENSVLA_PCRE2)
else()
  find_library(SENSVLA_PCRE2_LIB NAMES pcre2-8 REQUIRED)
endif()
if(TARGET PkgConfig::SENSVLA_UTF8PROC)
  set(SENSVLA_UTF8PROC_LIB PkgConfig::SENSVLA_UTF8PROC)
else()
  find_library(SENSVLA_UTF8PROC_LIB NAMES utf8proc REQUIRED)
endif()

sensvla_library(sensvla_text
  SOURCES
    added_tokens.cpp
    bpe.cpp
    byte_level.cpp
    normalize.cpp
    pretokenizer.cpp
    prompt.cpp
    reference_bpe.cpp
    reference_unicode.cpp
    tokenizer.cpp
    tokenizer_json.cpp
    utf8.cpp
  DEPS sensvla_core ${SENSVLA_PCRE2_LIB} ${SENSVLA_UTF8PROC_LIB})
# PCRE2's header needs the code-unit width chosen before it is included.
target_compile_definitions(sensvla_text PUBLIC PCRE2_CODE_UNIT_WIDTH=8)
