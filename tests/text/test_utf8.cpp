// UTF-8 validation and lossy decoding, the byte-level alphabet and NFC: the
// small pieces the tokenizer's correctness rests on.
#include <gtest/gtest.h>

#include "core/error.h"
#include "text/byte_level.h"
#include "text/normalize.h"
#include "text/utf8.h"

namespace sensvla::text {
namespace {

TEST(Utf8, AcceptsWellFormedText) {
  EXPECT_EQ(find_invalid_utf8(""), kValidUtf8);
  EXPECT_EQ(find_invalid_utf8("plain ascii text, long enough for the 8-byte path"), kValidUtf8);
  EXPECT_EQ(find_invalid_utf8("é中😀\xF4\x8F\xBF\xBF"), kValidUtf8);  // up to U+10FFFF
}

TEST(Utf8, FindsTheFirstIllFormedByte) {
  EXPECT_EQ(find_invalid_utf8("abc\x80"), 3u);                   // stray continuation byte
  EXPECT_EQ(find_invalid_utf8("ab\xC0\x80"), 2u);                // overlong NUL
  EXPECT_EQ(find_invalid_utf8("\xE0\x80\x80"), 0u);              // overlong 3-byte
  EXPECT_EQ(find_invalid_utf8("x\xED\xA0\x80"), 1u);             // surrogate U+D800
  EXPECT_EQ(find_invalid_utf8("12345678\xF4\x90\x80\x80"), 8u);  // above U+10FFFF
  EXPECT_EQ(find_invalid_utf8("ok\xE4\xB8"), 2u);                // truncated at the end
  EXPECT_EQ(find_invalid_utf8("\xF5"), 0u);                      // never a lead byte
}

TEST(Utf8, RequireValidNamesTheOffsetAndByte) {
  try {
    require_valid_utf8("hello\xFFworld", "stdin line 4");
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_EQ(e.kind(), Error::Kind::BadInput);
    EXPECT_STREQ(e.what(), "stdin line 4: invalid UTF-8 at byte offset 5 (byte 0xFF)");
  }
}

TEST(Utf8, LossyDecodingReplacesMaximalSubparts) {
  const std::string fffd = "\xEF\xBF\xBD";
  EXPECT_EQ(to_valid_utf8("a\xF0\x9F\x98"), "a" + fffd);  // one truncated sequence, one U+FFFD
  EXPECT_EQ(to_valid_utf8("\xC0\x80"), fffd + fffd);      // two bytes that never start a sequence
  EXPECT_EQ(to_valid_utf8("\xE4\xB8z"), fffd + "z");
  EXPECT_EQ(to_valid_utf8("\xED\xA0\x80"), fffd + fffd + fffd);  // surrogate: the lead is alone
  EXPECT_EQ(to_valid_utf8("fine é"), "fine é");
}

TEST(ByteLevel, KnownSpellingsAndRoundTripOfEveryByte) {
  EXPECT_EQ(bytes_to_byte_level(" "), "Ġ");
  EXPECT_EQ(bytes_to_byte_level("\n"), "Ċ");
  EXPECT_EQ(bytes_to_byte_level("a!~"), "a!~");
  EXPECT_EQ(byte_to_unicode()[0xAD], U'\u0143');  // soft hyphen is remapped
  std::string all;
  for (int b = 0; b < 256; ++b) all.push_back(static_cast<char>(b));
  std::string back;
  ASSERT_TRUE(byte_level_to_bytes(bytes_to_byte_level(all), &back));
  EXPECT_EQ(back, all);
  EXPECT_FALSE(byte_level_to_bytes("中", &back));  // not in the alphabet
}

TEST(Nfc, ComposesAcrossTheAsciiBoundary) {
  EXPECT_EQ(nfc("Cafe\u0301 ok"), "Caf\u00e9 ok");
  EXPECT_EQ(nfc("e\u0301"), "\u00e9");
  EXPECT_EQ(nfc("\u1100\u1161\u11a8"), "\uac01");    // Hangul jamo compose
  EXPECT_EQ(nfc("\u212b"), "\u00c5");                // singleton: ANGSTROM SIGN
  EXPECT_EQ(nfc("q\u0307\u0323"), "q\u0323\u0307");  // canonical reordering
  EXPECT_EQ(nfc("\u0958"), "\u0915\u093c");          // composition exclusion stays split
  EXPECT_EQ(nfc("only ascii\r\n"), "only ascii\r\n");
}

// Characters whose normalisation data is newer than the Rust tokenizers'
// NFC (Unicode 9.0) stay as they are and block reordering and composition
// across them, as there; utf8proc alone would change each of these.
TEST(Nfc, CharactersNewerThanTheReferenceAreInert) {
  EXPECT_EQ(nfc("x\u0c3c\u0334"), "x\u0c3c\u0334");      // TELUGU SIGN NUKTA (14.0, class 7) before a class-1 mark
  EXPECT_EQ(nfc("\u0301\u0c3c"), "\u0301\u0c3c");          // nor moved before a class-230 one
  EXPECT_EQ(nfc("\U00011938"), "\U00011938");              // DIVES AKURU VOWEL SIGN O (13.0) not decomposed
  EXPECT_EQ(nfc("\U00011935\U00011930"), "\U00011935\U00011930");  // nor composed
  EXPECT_EQ(nfc("e\u0c3c\u0301"), "e\u0c3c\u0301");        // no composition across it
  EXPECT_EQ(nfc("e\u0301\u0c3c"), "\u00e9\u0c3c");         // but up to it
  EXPECT_EQ(nfc_reference("e\u0301\u0c3c\u0334"), "\u00e9\u0c3c\u0334");
  EXPECT_FALSE(nfc_may_change("\u0c3c\U00011938"));
}

// The fast path may only skip characters NFC cannot touch: check it against
// utf8proc on the whole string for every code point, alone and between
// characters it could compose or reorder with.
TEST(Nfc, FastPathEqualsUtf8procForEveryCodePoint) {
  const char* contexts[][2] = {
      {"", ""}, {"a", "\u0301b"}, {"\u1100", "\u11a8"}, {"\u0b47", "\u0b3e"}, {"e\u0327", "x"}};
  size_t checked = 0;
  for (char32_t cp = 0x80; cp <= 0x10FFFF; ++cp) {
    if (cp >= 0xD800 && cp <= 0xDFFF) continue;
    std::string c;
    append_utf8(&c, cp);
    for (const auto& ctx : contexts) {
      const std::string s = ctx[0] + c + ctx[1];
      ASSERT_EQ(nfc(s), nfc_reference(s)) << "U+" << std::hex << static_cast<uint32_t>(cp);
      ++checked;
    }
  }
  EXPECT_GT(checked, 5000000u);
}

}  // namespace
}  // namespace sensvla::text
