"""Generates src/text/reference_unicode_tables.inc: where the Unicode data of
our libraries (PCRE2 10.42: Unicode 14.0; utf8proc 2.8: Unicode 15.0) differs
from what Hugging Face `tokenizers` uses, measured on the Rust library itself.

The Rust library's pre-tokeniser regex runs on Oniguruma, whose tables are
newer than PCRE2's (Unicode 16.0 in tokenizers 0.23.3), and its NFC comes
from the crate unicode-normalization-alignments 0.1.12, whose tables are
Unicode 9.0. So, per code point:

  letters, numbers   Rust's \\p{L} / \\p{N} minus Unicode 14.0's (Python 3.11's
                     unicodedata, the same version as PCRE2 10.42): added to
                     the classes of the pattern before PCRE2 compiles it;
  NFC                characters that have normalisation data today (a
                     combining class, a canonical decomposition, a part in a
                     composition; the `regex` module's current tables) but
                     that the Rust NFC leaves alone: our NFC treats them as
                     inert starters.

Each property is read off the Rust library with small probes (a letter
joins "a" into one word, a number splits "cc" into two, NFD reorders a mark
after U+0345 ...). It also checks that Rust's \\s is exactly Unicode
White_Space, which the C++ side writes out by hand. Run it after upgrading
tokenizers, PCRE2 or utf8proc (tests/text/test_tokenizer_hf_parity.cpp,
EveryCodePointMatchesRust, says when):

  python scripts/reference/tokenizer_unicode_tables.py TOKENIZER_JSON > src/text/reference_unicode_tables.inc
"""
import os
import sys
import unicodedata

os.environ.setdefault("RAYON_NUM_THREADS", "1")

import regex  # noqa: E402
import tokenizers  # noqa: E402
from tokenizers import normalizers  # noqa: E402

WHITE_SPACE = set(range(0x9, 0xE)) | {0x20, 0x85, 0xA0, 0x1680, 0x2028, 0x2029, 0x202F, 0x205F, 0x3000}
WHITE_SPACE |= set(range(0x2000, 0x200B))


def scalar_values():
    return (cp for cp in range(0x110000) if not 0xD800 <= cp <= 0xDFFF)


def ranges(cps):
    out = []
    for cp in sorted(cps):
        if out and out[-1][1] == cp - 1:
            out[-1][1] = cp
        else:
            out.append([cp, cp])
    return out


def regex_classes(pre_tokenize):
    """Rust's \\p{L}, \\p{N} and \\s, probed through the Qwen3 Split regex."""
    letters, numbers, spaces = set(), set(), set()
    for cp in scalar_values():
        c = chr(cp)
        if len(pre_tokenize("a" + c)) == 1:  # [^\r\n\p{L}\p{N}]?\p{L}+ takes both
            letters.add(cp)
        elif len(pre_tokenize(c + c)) == 2:  # \p{N} is one digit per word
            numbers.add(cp)
        elif cp == 0x20 or len(pre_tokenize("x" + c + "!")) == 3:  # \s+ alone, else ' ?[^\s..]+' takes "c!"
            spaces.add(cp)
    return letters, numbers, spaces


def composition_pairs():
    """Unicode 14.0's primary composites: code point -> [composite] for both of its parts."""
    pairs = {}
    for cp in scalar_values():
        d = unicodedata.decomposition(chr(cp))
        if d and not d.startswith("<") and len(d.split()) == 2:
            first, second = (int(x, 16) for x in d.split())
            if unicodedata.normalize("NFC", chr(first) + chr(second)) == chr(cp):
                pairs.setdefault(first, []).append(cp)
                pairs.setdefault(second, []).append(cp)
    return pairs


def nfc_unknown_to_rust():
    """Characters with normalisation data today that the Rust NFC does not know."""
    nfd = normalizers.NFD().normalize_str
    nfc = normalizers.NFC().normalize_str
    has_class = regex.compile(r"\P{ccc=0}")
    decomposes = regex.compile(r"\p{dt=can}")
    composes_back = regex.compile(r"\p{NFC_QC=M}")
    pairs = composition_pairs()
    unknown = set()
    for cp in scalar_values():
        c = chr(cp)
        known = True
        if decomposes.match(c):
            known = nfd(c) != c
        elif has_class.match(c):  # NFD moves a mark of class < 240 before U+0345, one of class > 220 after U+0316
            known = nfd("\u0345" + c) != "\u0345" + c or nfd(c + "\u0316") != c + "\u0316"
        if known and (composes_back.match(c) or cp in pairs):
            if cp in pairs:  # known if Rust composes any of its pairs
                known = any(nfc(unicodedata.normalize("NFD", chr(d))) == chr(d) for d in pairs[cp])
            else:  # composes today but in no pair of Unicode 14.0, unless it is a Hangul V or T jamo
                known = 0x1161 <= cp <= 0x1175 or 0x11A8 <= cp <= 0x11C2
        if not known:
            unknown.add(cp)
    return unknown


def emit(name, comment, cps):
    print("// " + comment)
    print("constexpr CodePointRange %s[] = {" % name)
    rs = ranges(cps)
    line = " "
    for a, b in rs:
        item = " {0x%04X, 0x%04X}," % (a, b)
        if len(line) + len(item) > 118:
            print(line)
            line = " "
        line += item
    print(line)
    print("};")
    print()


def main():
    if len(sys.argv) != 2:
        sys.exit("usage: tokenizer_unicode_tables.py TOKENIZER_JSON > src/text/reference_unicode_tables.inc")
    tokenizer = tokenizers.Tokenizer.from_file(sys.argv[1])
    letters, numbers, spaces = regex_classes(tokenizer.pre_tokenizer.pre_tokenize_str)
    if spaces != WHITE_SPACE:
        sys.exit("Rust's \\s is not Unicode White_Space: extra %s, missing %s" % (
            sorted(map(hex, spaces - WHITE_SPACE)), sorted(map(hex, WHITE_SPACE - spaces))))
    old_letters = {cp for cp in scalar_values() if unicodedata.category(chr(cp)).startswith("L")}
    old_numbers = {cp for cp in scalar_values() if unicodedata.category(chr(cp)).startswith("N")}
    if old_letters - letters or old_numbers - numbers:
        sys.exit("Rust drops Unicode 14.0 letters or numbers; a table of additions cannot say so: %s" % sorted(
            map(hex, (old_letters - letters) | (old_numbers - numbers)))[:20])
    unknown = nfc_unknown_to_rust()

    print("// Generated by scripts/reference/tokenizer_unicode_tables.py from Hugging Face tokenizers %s" %
          tokenizers.__version__)
    print("// (Python %s, unicodedata %s, regex %s). Do not edit; see reference_unicode.h." % (
        sys.version.split()[0], unicodedata.unidata_version, regex.__version__))
    print()
    emit("kLettersBeyondUnicode14", "\\p{L} in the reference's regex engine, not in Unicode 14.0.", letters - old_letters)
    emit("kNumbersBeyondUnicode14", "\\p{N} in the reference's regex engine, not in Unicode 14.0.", numbers - old_numbers)
    emit("kUnknownToReferenceNfc", "Normalisation data the reference's NFC does not have: inert starters.", unknown)


if __name__ == "__main__":
    main()
