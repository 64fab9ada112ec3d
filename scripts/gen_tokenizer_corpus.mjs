// Writes tests/data/tokenizer_corpus.jsonl: the strings the tokenizer golden
// test runs on, one JSON string per line. Hand-written cases cover each
// category the tokenizer must get right (prose, contractions in every case,
// numbers, whitespace, punctuation, many scripts, emoji, text NFC changes,
// special tokens inline); seeded random mixtures of them add the
// combinations nobody thinks of. Deterministic: rerunning gives the same file.
//
//   node scripts/gen_tokenizer_corpus.mjs [--out PATH]
import { writeFileSync } from "node:fs";
import { dirname, join } from "node:path";
import { fileURLToPath } from "node:url";

const root = join(dirname(fileURLToPath(import.meta.url)), "..");
const outArg = process.argv.indexOf("--out");
const out = outArg > 0 ? process.argv[outArg + 1] : join(root, "tests/data/tokenizer_corpus.jsonl");

// mulberry32: small, seedable, identical in every JS engine.
function rng(seed) {
  return () => {
    seed = (seed + 0x6d2b79f5) | 0;
    let t = Math.imul(seed ^ (seed >>> 15), 1 | seed);
    t = (t + Math.imul(t ^ (t >>> 7), 61 | t)) ^ t;
    return ((t ^ (t >>> 14)) >>> 0) / 4294967296;
  };
}
const rand = rng(20261213);
const pick = (list) => list[Math.floor(rand() * list.length)];

const prose = [
  "The wheel loader approaches the gravel pile from the north side.",
  "Lower the bucket, drive forward slowly and fill it to the rim.",
  "Dump the load into the hopper, then reverse ten metres and stop.",
  "Keep a safe distance from the excavator working on the left.",
  "If a person enters the work zone, stop immediately and wait.",
  "Scoop sand from the stockpile and load the truck parked at bay 3.",
  "Drive to the charging station when the battery drops below 20%.",
  "Level the ground in front of the ramp before the next delivery.",
  "The front camera is dirty; rely on the lidar for the last metre.",
  "Raise the boom to full height, tilt the bucket back, hold.",
  "Carry the pallet of bricks to the north gate without tipping it.",
  "Turn right at the cone, follow the yellow line to the crusher.",
  "Back up carefully: the rear view shows a pothole behind the left wheel.",
  "Fill the trench with the excavated soil and compact it twice.",
  "Stop. Wait for the dump truck to leave, then continue loading.",
  "What is in the bucket right now?",
  "Describe the scene in one sentence.",
  "Task: load gravel into the red truck.",
  "Pick up the snow near the entrance and push it against the fence.",
  "The operator said the pile is wet, so take smaller bites.",
  "Hello, world!",
  "Hello world",
  "hello WORLD",
  "A quick brown fox jumps over the lazy dog.",
  "THE QUICK BROWN FOX JUMPS OVER THE LAZY DOG",
  "It was the best of times, it was the worst of times.",
  "Mr. Smith arrived at 9 a.m. on Monday, e.g. before the rain.",
  "Please answer in JSON: {\"action\": \"dump\", \"speed\": 0.5}",
  "user: move forward\nassistant: moving forward at 1 m/s",
  "You are a helpful assistant that controls a wheel loader.",
  "Bucket fill level: 85 %; engine temperature: 92 °C; hydraulic pressure: 210 bar.",
  "Step 1) approach. Step 2) scoop. Step 3) lift. Step 4) dump.",
  "The site plan (rev. B) shows three stockpiles: A, B and C.",
  "Don't dump on the road; it's closed until tomorrow.",
  "The loader's bucket holds 3.5 m³ of material.",
  "camelCaseIdentifier snake_case_identifier kebab-case-identifier",
  "https://example.com/sites/quarry-7/plan?rev=3&view=top#north",
  "user@example.org",
  "C:\\Users\\operator\\logs\\run_0042.mcap",
  "/data/logs/2026-12-13/front_camera/000123.jpg",
];

const contractionWords = ["it", "he", "she", "we", "you", "they", "I", "that", "there", "who", "Bob", "loader", "don", "can", "isn", "won", "shouldn"];
const suffixes = ["s", "t", "re", "ve", "m", "ll", "d"];
// Every case pattern of each suffix: all lower, all upper, and each mixed form.
function casings(s) {
  let forms = [""];
  for (const ch of s) forms = forms.flatMap((f) => [f + ch.toLowerCase(), f + ch.toUpperCase()]);
  return forms;
}
const contractions = [];
for (const sfx of suffixes) {
  for (const form of casings(sfx)) {
    contractions.push(`${pick(contractionWords)}'${form}`);
    contractions.push(`'${form}`);
    contractions.push(` '${form} ok`);
    contractions.push(`${pick(contractionWords).toUpperCase()}'${form} ${pick(prose)}`);
  }
}
contractions.push(
  "don’t (curly apostrophe)", "it’s", "''s", "'''", "rock'n'roll", "'sup", "'S'S'S", "x'llx", "y'all'd've",
  "O'Neil's loader", "the 90's", "'", "' s", "'s's", "I'M SURE WE'LL", "They'Ve", "YOU'rE", "we'LL", "HE'D", "she'D've",
);

const numbers = [
  "0", "7", "42", "123", "2026", "12345", "1234567890", "3.14159265358979", "-273.15", "+49 30 1234567",
  "1,000,000", "1.000.000,50", "0x1F2E3D", "0b101101", "1e-9", "6.02e23", "2026-12-13T23:41:18Z", "12:30:45.123",
  "v1.2.3-rc4", "ISO 8601", "A4", "4x4", "i7-12700K", "3/4", "50%", "$19.99", "€ 1 234,56", "¥5000", "#42", "No. 9",
  "123456789012345678901234567890123456789012345678901234567890",
  "9999999999999999999999", "00000000", "1 2 3 4 5 6 7 8 9 10", "１２３４５", "٠١٢٣٤٥٦٧٨٩", "०१२३४५", "๑๒๓",
  "x²+y²=z²", "½ ¾ ⅓", "Ⅻ", "①②③", "3.5m³", "10km/h", "-0", "1_000_000", "π≈3.14",
];

const whitespace = [
  "", " ", "  ", "   ", "          ", "\t", "\t\t", "\n", "\n\n", "\n\n\n\n", "\r\n", "\r\n\r\n", "\r", "\r\r\n",
  "a b", "a  b", "a   b", "a    b", " a", "  a", "a ", "a  ", "a   ", " a ", "a\tb", "a\t\tb", "a \tb", "a\t b",
  "a\nb", "a\n\nb", "a \nb", "a\n b", "a \n b", "a  \n  b", "line one\r\nline two\r\n", "ends with spaces   ",
  "   starts with spaces", "tab\tseparated\tvalues\t", "trailing newline\n", "trailing spaces and newline  \n",
  "\n  indented\n    more\n", "x\u00a0y", "x\u00a0\u00a0y", "x\u3000y", "x\u2009y", "x\u202fy", "x \u00a0 y",
  "\u2028", "a\u2028b", "a\u2029b", "  \t  \n  \r\n  ", "word \n\n\n word", "\t\tdef f(x):\n\t\t\treturn x\n",
  "a\u000bb", "a\u000cb", "a\r\nb\rc\nd",
];

const punctuation = [
  "!", "!!", "!!!", "?!", "?!?!", "...", "…", "—", "–", "--", "---", "->", "=>", "<=", "!=", "==", "===",
  "<<>>", "{}", "[]", "()", "({[<>]})", "\"\"", "''", "``", "#$%^&*", "://", "a...b", "a!!!\n\n", "end.", "end.\n",
  "Hi!!! How are you???", "wait---what", "«quoted»", "„German“", "‹›", "『日本』", "【注意】", "¿Qué?", "¡Hola!",
  "x = (a + b) * c / d - e % f;", "if (x > 0 && y < 0) { return -1; }", "for i in range(10):\n    print(i)\n",
  "#include <vector>", "std::vector<int> v{1, 2, 3};", "<div class=\"a\">text</div>", "SELECT * FROM t WHERE id=1;",
  "~/.config/sensvla/config.toml", "@user #tag $var %s &amp;", "a|b|c", "\\n\\t\\\\", "****", "____", "....", ",,,,",
  ";;;", "::", "!?.,;:", "•", "·", "§ 12 (3)", "©®™", "°C", "±0.5", "→←↑↓", "✓✗", "∑∫√∞", "==>\n", " ?!\r\n",
];

const scripts = [
  "Café crème brûlée à la française", "naïve façade coöperate", "Größe Übung ärgerlich Straße", "Ærøskøbing",
  "Łódź Gdańsk żółć", "Tiếng Việt có dấu: Hà Nội, Đà Nẵng", "Ångström İstanbul ıi", "ÀÉÎÕÜ àéîõü ÇÑ",
  "中文测试：轮式装载机正在装载砾石。", "你好，世界！", "前方有障碍物，请停车。", "日本語のテキストです。ひらがな、カタカナ。",
  "ホイールローダーが砂利を積み込みます", "한국어 텍스트: 휠 로더가 자갈을 싣습니다.", "안녕하세요",
  "Русский текст: погрузчик загружает гравий.", "Привет, мир!", "ЁЛКА ёлка", "Українська мова: їжак, ґанок",
  "Български език", "Српски: Ђорђе", "العربية: الجرافة تحمل الحصى.", "مرحبا بالعالم", "فارسی: سلام دنیا",
  "עברית: שלום עולם", "हिन्दी: व्हील लोडर बजरी लोड करता है।", "नमस्ते दुनिया", "संस्कृतम्", "ภาษาไทย: รถตักล้อยาง",
  "สวัสดีครับ", "Ελληνικά: καλημέρα κόσμε", "ΑΒΓΔ αβγδ", "ქართული ენა", "Հայերեն լեզու", "தமிழ் மொழி",
  "বাংলা ভাষা", "ગુજરાતી", "ਪੰਜਾਬੀ", "తెలుగు", "ಕನ್ನಡ", "മലയാളം", "සිංහල", "ພາສາລາວ", "ខ្មែរ", "မြန်မာ",
  "አማርኛ", "ᐃᓄᒃᑎᑐᑦ", "Ꭰꮳꮃ", "𝐁𝐨𝐥𝐝 𝑖𝑡𝑎𝑙𝑖𝑐", "ｆｕｌｌｗｉｄｔｈ ＡＢＣ", "mixed English и русский и 中文 и العربية",
];

const emoji = [
  "😀", "😀😃😄", "👍", "👍🏽", "👍🏿👍🏻", "❤️", "❤", "✨🚜✨", "🚜", "🏗️", "⚠️ danger", "🔥🔥🔥",
  "👨‍👩‍👧‍👦", "👩‍🔧", "🧑🏽‍🚀", "🏳️‍🌈", "🏴‍☠️", "👁️‍🗨️", "🇩🇪", "🇺🇸🇬🇧🇫🇷", "🇯🇵 flag", "🏴󠁧󠁢󠁳󠁣󠁴󠁿",
  "1️⃣2️⃣3️⃣", "#️⃣", "©️", "☺︎", "the loader 🚜 is full 🪨🪨", "ok👌", "🤷‍♂️", "🧪⚙️🛠️", "🦺 safety vest",
];

const decomposed = [
  "e\u0301", "Cafe\u0301", "A\u030a", "An\u0303o", "u\u0308ber", "o\u0302", "a\u0323\u0302", "a\u0302\u0323",
  "q\u0307\u0323", "\u1100\u1161", "\u1100\u1161\u11a8", "\u1112\u1161\u11ab\u1100\u116e\u11a8", "\u212b", "\u2126",
  "\u212a", "\u0958", "\u0915\u093c", "\u00c5", "A\u0301\u0301", "e\u0301\u0327", "E\u0327\u0306", "\u1e9b\u0323",
  "Vie\u0323\u0302t Nam", "n\u0303", "\u0041\u030a\u0323", "\u0387", "\u037e", "\u2000\u2001", "\u0340\u0341",
  "\u0344", "\uf900", "\ufa10", "\u{2f800}", "\u0622", "\u0627\u0653", "\u09c7\u09be", "\u0b47\u0b3e",
  "\u0cc6\u0cc2", "\u0dd9\u0dcf", "\u1025\u102e", "\u3099", "\u304b\u3099", "\u30cf\u309a", "I\u0307",
];

const specials = [
  "<|im_start|>", "<|im_end|>", "<|endoftext|>", "<|im_start|>user\nhello<|im_end|>\n<|im_start|>assistant\n",
  "<|vision_start|><|image_pad|><|image_pad|><|vision_end|>", "a<|image_pad|>b", "<|video_pad|>", "<|vision_pad|>",
  "<think>\n\n</think>\n\n", "<tool_call>{\"name\": \"dump\"}</tool_call>", "<tool_response>ok</tool_response>",
  "<|fim_prefix|>def f():<|fim_suffix|>\n<|fim_middle|>", "<|repo_name|>sensvla<|file_sep|>main.cpp",
  "<|object_ref_start|>the truck<|object_ref_end|><|box_start|>(10,20),(30,40)<|box_end|>",
  "<|quad_start|>x<|quad_end|>", "<|im_start", "<|im_start|", "im_start|>", "<<|im_end|>>", "<|im_end|><|im_end|>",
  " <|im_end|> ", "text<|endoftext|>more text", "<|IM_START|>", "< |im_start| >", "<|im_start|><|im_start|>",
  "<|endoftext|>\n", "\n<|endoftext|>", "   <|im_start|>   ", "é<|im_end|>\u0301", "<think>", "</think>", "<thinking>",
];

const longCases = [
  "a".repeat(2000), " ".repeat(1000), "\n".repeat(300), "ab".repeat(700), "!".repeat(500), "1234567890".repeat(50),
  "🚜".repeat(200), "中".repeat(400), "word ".repeat(400), "Supercalifragilisticexpialidocious".repeat(20),
  "QmFzZTY0IGVuY29kZWQgYmxvYiBvZiBhIGpwZWcgZnJhbWUgZnJvbSB0aGUgZnJvbnQgY2FtZXJhIHdpdGggbm9pc2U=".repeat(8),
  prose.join(" "), prose.join("\n"), scripts.join(" "), emoji.join(""), punctuation.join(" "),
];

const misc = [
  "\u0000", "a\u0000b", "\u0007", "\u007f", "\u001b[31mred\u001b[0m", "\ufffd", "\u200b", "zero\u200bwidth",
  "\u200d", "\u200c", "\u00ad", "soft\u00adhyphen", "\ue000", "\u{10ffff}", "\u{1f600}", "\u{20000}",
  "x", "X", "é", "ß", "İ", "ǅ", "ﬁ", "Ⅰ", "〇", "ー", "・", "ـ", "ًٌٍ",
  // Spaces at the edges of \s: U+180E left White_Space in Unicode 6.3.
  "a \u180e b", "a\u1680\u1680b", "a \u2007 b", "a \u205f b",
];

const categories = [prose, contractions, numbers, whitespace, punctuation, scripts, emoji, decomposed, specials, misc];
const glue = ["", " ", "  ", "\n", "\r\n", "\t", ", ", ". ", "!\n\n", " - ", "'", "\u00a0"];

// Random mixtures of pieces from two to five categories.
const mixtures = [];
while (mixtures.length < 700) {
  const parts = 2 + Math.floor(rand() * 4);
  let s = "";
  for (let i = 0; i < parts; ++i) s += (i ? pick(glue) : "") + pick(pick(categories));
  if (rand() < 0.2) s = s.toUpperCase();
  if (rand() < 0.1) s = s.normalize("NFD");
  mixtures.push(s);
}

// JavaScript's \s differs from Unicode White_Space in two characters: it
// lacks U+0085 (NEL) and adds U+FEFF (BOM). PCRE2, Hugging Face's Rust
// tokenizers (Oniguruma) and Python's `regex` follow White_Space, so the JS
// reference splits text with those two characters differently from the
// tokenizer the model was trained with. docs/tokenizer.md explains;
// test_tokenizer_golden.cpp pins our behaviour. They stay out of the corpus.
const jsOnlyWhitespaceRules = /[\u0085\ufeff]/u;
const all = [...new Set([...prose, ...contractions, ...numbers, ...whitespace, ...punctuation, ...scripts, ...emoji,
                         ...decomposed, ...specials, ...longCases, ...misc, ...mixtures])].filter((s) => !jsOnlyWhitespaceRules.test(s));
writeFileSync(out, all.map((s) => JSON.stringify(s)).join("\n") + "\n");
console.log(`wrote ${all.length} strings to ${out}`);
