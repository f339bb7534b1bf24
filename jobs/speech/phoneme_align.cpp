#include "jobs/speech/phoneme_align.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <map>
#include <memory>
#include <mutex>
#include <sstream>

extern "C" {
#include <pocketsphinx.h>
#include <sphinxbase/err.h>
#include <sphinxbase/fsg_model.h>
#include <sphinxbase/jsgf.h>
}

#include "jobs/base/error.h"
#include "jobs/base/inputs.h"
#include "jobs/media/av_util.h"

namespace prosody::jobs {
namespace {

const std::string kModelDir = PROSODY_SPHINX_MODELDIR;  // pkg-config pocketsphinx's modeldir

// The acoustic model's 39 ARPAbet phones (cmudict-en-us's set, stress removed).
constexpr const char* kPhones[] = {"AA", "AE", "AH", "AO", "AW", "AY", "B",  "CH", "D",  "DH", "EH", "ER", "EY",
                                   "F",  "G",  "HH", "IH", "IY", "JH", "K",  "L",  "M",  "N",  "NG", "OW", "OY",
                                   "P",  "R",  "S",  "SH", "T",  "TH", "UH", "UW", "V",  "W",  "Y",  "Z",  "ZH"};

using Dictionary = std::map<std::string, std::vector<std::vector<std::string>>>;

// cmudict-en-us.dict: "word PH ON ES", alternatives as "word(2) ...". Read once per process.
const Dictionary& dictionary() {
  static std::once_flag once;
  static Dictionary dict;
  std::call_once(once, [] {
    std::ifstream in(kModelDir + "/en-us/cmudict-en-us.dict");
    std::string line;
    while (std::getline(in, line)) {
      std::istringstream fields(line);
      std::string word, phone;
      fields >> word;
      if (const size_t paren = word.find('('); paren != std::string::npos) word.resize(paren);
      std::vector<std::string> phones;
      while (fields >> phone) {
        phone.erase(std::remove_if(phone.begin(), phone.end(), [](char c) { return std::isdigit(static_cast<unsigned char>(c)); }),
                    phone.end());
        phones.push_back(phone);
      }
      if (!word.empty() && !phones.empty()) dict[word].push_back(std::move(phones));
    }
  });
  return dict;
}

// Letter rules for words the dictionary lacks: crude, but they keep the alignment's phone count
// close so that the words around an unknown name still land.
std::vector<std::string> spellByRules(const std::string& word) {
  static const std::pair<std::string_view, std::string_view> kDigraphs[] = {
      {"th", "TH"}, {"sh", "SH"}, {"ch", "CH"}, {"ph", "F"}, {"ck", "K"}, {"ng", "NG"}, {"ee", "IY"}, {"oo", "UW"},
      {"ea", "IY"}, {"ai", "EY"}, {"ay", "EY"}, {"ou", "AW"}, {"ow", "OW"}, {"oa", "OW"}, {"qu", "K W"}, {"wh", "W"}};
  static const char* kLetters[26] = {"AE", "B", "K", "D", "EH", "F", "G", "HH", "IH", "JH", "K", "L", "M",
                                     "N",  "AA", "P", "K", "R", "S", "T", "AH", "V", "W", "K S", "Y", "Z"};
  std::vector<std::string> out;
  auto push = [&](std::string_view phones) {
    std::istringstream in{std::string(phones)};
    std::string p;
    while (in >> p)
      if (out.empty() || out.back() != p) out.push_back(p);
  };
  for (size_t i = 0; i < word.size();) {
    bool matched = false;
    for (const auto& [letters, phones] : kDigraphs)
      if (word.compare(i, letters.size(), letters) == 0) {
        push(phones);
        i += letters.size();
        matched = true;
        break;
      }
    if (matched) continue;
    const char c = word[i++];
    if (c >= 'a' && c <= 'z' && !(c == 'e' && i == word.size() && word.size() > 2)) push(kLetters[c - 'a']);  // silent final e
  }
  return out;
}

std::string spellNumber(int n) {
  static const char* kOnes[] = {"zero", "one", "two", "three", "four", "five", "six", "seven", "eight", "nine",
                                "ten", "eleven", "twelve", "thirteen", "fourteen", "fifteen", "sixteen", "seventeen", "eighteen", "nineteen"};
  static const char* kTens[] = {"", "", "twenty", "thirty", "forty", "fifty", "sixty", "seventy", "eighty", "ninety"};
  if (n < 20) return kOnes[n];
  if (n < 100) return std::string(kTens[n / 10]) + (n % 10 ? std::string(" ") + kOnes[n % 10] : "");
  return std::string(kOnes[n / 100]) + " hundred" + (n % 100 ? " " + spellNumber(n % 100) : "");
}

// Mono float at any rate -> 16 kHz signed 16-bit, what the acoustic model was trained on.
std::vector<int16_t> to16k(std::span<const float> mono, double sampleRate) {
  AVChannelLayout layout = AV_CHANNEL_LAYOUT_MONO;
  SwrContext* raw = nullptr;
  av::check(swr_alloc_set_opts2(&raw, &layout, AV_SAMPLE_FMT_S16, 16000, &layout, AV_SAMPLE_FMT_FLT, int(sampleRate), 0, nullptr),
            "swr_alloc_set_opts2", "transcript alignment", Exit::Software);
  av::SwrPtr swr(raw);
  av::check(swr_init(swr.get()), "swr_init", "transcript alignment", Exit::Software);
  std::vector<int16_t> out(size_t(double(mono.size()) * 16000.0 / sampleRate) + 64);
  auto* dst = reinterpret_cast<uint8_t*>(out.data());
  const auto* src = reinterpret_cast<const uint8_t*>(mono.data());
  int got = av::check(swr_convert(swr.get(), &dst, int(out.size()), &src, int(mono.size())), "swr_convert", "transcript alignment",
                      Exit::Software);
  uint8_t* tail = reinterpret_cast<uint8_t*>(out.data() + got);
  got += av::check(swr_convert(swr.get(), &tail, int(out.size()) - got, nullptr, 0), "swr_convert", "transcript alignment", Exit::Software);
  out.resize(size_t(got));
  return out;
}

struct DecoderDeleter {
  void operator()(ps_decoder_t* d) const { ps_free(d); }
};
struct ConfigDeleter {
  void operator()(cmd_ln_t* c) const { cmd_ln_free_r(c); }
};
struct JsgfDeleter {
  void operator()(jsgf_t* g) const { jsgf_grammar_free(g); }
};

// Grammar tokens are unique per (word, pronunciation, phone): "w3a0p2" is the third phone of the
// first pronunciation of word 3, so the decoder's path reads back as words and phones.
struct Token {
  size_t word;
  std::string phone;
};

}  // namespace

std::vector<std::string> transcriptWords(const std::string& text) {
  std::vector<std::string> words;
  std::string current;
  auto flush = [&] {
    if (current.empty()) return;
    const bool digits = std::all_of(current.begin(), current.end(), [](char c) { return std::isdigit(static_cast<unsigned char>(c)); });
    if (digits && current.size() <= 3) {
      std::istringstream spelled(spellNumber(std::stoi(current)));
      std::string w;
      while (spelled >> w) words.push_back(w);
    } else if (digits) {
      for (char c : current) words.push_back(spellNumber(c - '0'));
    } else {
      while (!current.empty() && current.back() == '\'') current.pop_back();
      while (!current.empty() && current.front() == '\'') current.erase(current.begin());
      if (!current.empty()) words.push_back(current);
    }
    current.clear();
  };
  for (char c : text) {
    const auto u = static_cast<unsigned char>(c);
    // Digits and letters run together ("49ers", "p2") are separate words: the number is spelled.
    if (!current.empty() && bool(std::isdigit(u)) != bool(std::isdigit(static_cast<unsigned char>(current.back())))) flush();
    if (std::isalnum(u) || c == '\'') current += char(std::tolower(u));
    else flush();
  }
  flush();
  return words;
}

std::vector<std::vector<std::string>> pronunciations(const std::string& word) {
  const Dictionary& dict = dictionary();
  const auto it = dict.find(word);
  return it == dict.end() ? std::vector<std::vector<std::string>>{} : it->second;
}

std::string transcriptMismatch(const AlignmentScore& j) {
  char text[320];
  std::snprintf(text, sizeof(text),
                "transcript: does not match the audio (alignment score %.2f < %.2f: its words fit %.2f nats per speech frame worse than "
                "the audio's own phones, %.0f%% of them at implausible speed)",
                j.score, kAlignmentThreshold, j.acousticGap, 100.0 * j.implausibleShare);
  return text;
}

namespace {

// PocketSphinx with the US English acoustic model, no dictionary (every grammar word is added with
// its one phone) and wide beams: with the defaults a single misheard word prunes every path to the
// grammar's end.
struct Recogniser {
  std::unique_ptr<cmd_ln_t, ConfigDeleter> config;
  std::unique_ptr<ps_decoder_t, DecoderDeleter> ps;
};
Recogniser startRecogniser() {
  err_set_logfp(nullptr);  // PocketSphinx logs every setting to stderr otherwise
  const std::string hmm = kModelDir + "/en-us/en-us";
  Recogniser r;
  r.config.reset(cmd_ln_init(nullptr, ps_args(), TRUE, "-hmm", hmm.c_str(), "-dict", "/dev/null", "-remove_silence", "no", "-bestpath", "no",
                             "-beam", "1e-150", "-pbeam", "1e-150", "-wbeam", "1e-120", "-maxhmmpf", "-1", nullptr));
  if (!r.config) throw Error(Exit::Software, hmm + ": cannot configure PocketSphinx");
  r.ps.reset(ps_init(r.config.get()));
  if (!r.ps) throw Error(Exit::Software, hmm + ": cannot load the acoustic model (install pocketsphinx-en-us)");
  return r;
}

// The transcript as a JSGF grammar that is exactly its phone sequence: each phone of each
// pronunciation a word of its own (w<word>a<alternative>p<phone>), the alternatives of a word in
// parentheses. Words the dictionary lacks are spelled by letter rules and listed in `guessed`.
struct TranscriptGrammar {
  std::map<std::string, Token> tokens;
  std::vector<std::string> order;  // the tokens' names in grammar order
  std::string text;
};
TranscriptGrammar transcriptGrammar(const std::vector<std::string>& words, std::vector<std::string>& guessed) {
  TranscriptGrammar g;
  g.text = "#JSGF V1.0;\ngrammar align;\npublic <utterance> =";
  for (size_t w = 0; w < words.size(); ++w) {
    std::vector<std::vector<std::string>> prons = pronunciations(words[w]);
    if (prons.empty()) {
      prons.push_back(spellByRules(words[w]));
      if (prons.back().empty()) throw Error(Exit::DataErr, "transcript: \"" + words[w] + "\": no pronunciation (not in the dictionary, and no letters to spell)");
      guessed.push_back(words[w]);
    }
    g.text += " (";
    for (size_t a = 0; a < prons.size(); ++a) {
      g.text += a ? " |" : "";
      for (size_t p = 0; p < prons[a].size(); ++p) {
        const std::string name = "w" + std::to_string(w) + "a" + std::to_string(a) + "p" + std::to_string(p);
        g.tokens[name] = {w, prons[a][p]};
        g.order.push_back(name);
        g.text += " " + name;
      }
    }
    g.text += " )";
  }
  g.text += ";\n";
  return g;
}

// The audio-only path: a loop over every phone, each a one-phone word, searched on the same
// features with the same beams. (PocketSphinx's allphone search does the same job thirty times
// slower here: 13 s against 0.4 s for a 4 s line.)
const std::string kLoopWord = "loop_";  // the loop's words: loop_AA, loop_AE, ...
std::string phoneLoopGrammar() {
  std::string loop = "#JSGF V1.0;\ngrammar free;\npublic <loop> = (";
  for (size_t p = 0; p < std::size(kPhones); ++p) loop += std::string(p ? " | " : " ") + kLoopWord + kPhones[p];
  return loop + " )+;\n";
}

// Every grammar word with its one phone, the transcript's then the loop's. Only the last word
// added rebuilds the search structures.
void addGrammarWords(ps_decoder_t* ps, const TranscriptGrammar& g, const std::vector<std::string>& words) {
  std::vector<std::pair<std::string, std::string>> entries;
  for (const std::string& name : g.order) entries.emplace_back(name, g.tokens.at(name).phone);
  for (const char* phone : kPhones) entries.emplace_back(kLoopWord + phone, phone);
  for (size_t i = 0; i < entries.size(); ++i) {
    const auto& [name, phone] = entries[i];
    if (ps_add_word(ps, name.c_str(), phone.c_str(), i + 1 == entries.size()) >= 0) continue;
    const auto token = g.tokens.find(name);
    if (token == g.tokens.end()) throw Error(Exit::Software, "transcript: phone " + phone + " is not in the acoustic model");
    throw Error(Exit::DataErr, "transcript: \"" + words[token->second.word] + "\": phone " + phone + " is not in the acoustic model");
  }
}

// A grammar built here rather than through ps_set_jsgf_string, which in 5prealpha never frees the
// parsed JSGF (about 20 KB a line, found by LeakSanitizer).
void setGrammar(const Recogniser& r, const std::string& text, const char* name) {
  std::unique_ptr<jsgf_t, JsgfDeleter> jsgf(jsgf_parse_string(text.c_str(), nullptr));
  jsgf_rule_t* rule = jsgf ? jsgf_get_public_rule(jsgf.get()) : nullptr;
  fsg_model_t* fsg = rule ? jsgf_build_fsg(jsgf.get(), rule, ps_get_logmath(r.ps.get()), float(cmd_ln_float32_r(r.config.get(), "-lw"))) : nullptr;
  const bool set = fsg && ps_set_fsg(r.ps.get(), name, fsg) >= 0;
  if (fsg) fsg_model_free(fsg);  // the search holds its own reference
  if (!set) throw Error(Exit::Software, std::string("transcript: PocketSphinx rejected the ") + name + " grammar");
}

// Per 10 ms frame of the best path of a search over the whole signal: its acoustic log-likelihood
// (each segment's spread evenly over its frames) and whether a word's phone (not silence or a
// filler) covers it. PocketSphinx keeps senone scores 10 bits down (SENSCR_SHIFT); scaled back
// they are nats.
struct Path {
  std::vector<double> score;
  std::vector<uint8_t> speech;
};
Path decodePath(ps_decoder_t* ps, const std::vector<int16_t>& pcm, const char* search, const std::map<std::string, Token>& tokens) {
  if (ps_set_search(ps, search) < 0) throw Error(Exit::Software, std::string("transcript: PocketSphinx cannot select its ") + search + " search");
  ps_start_utt(ps);
  ps_process_raw(ps, pcm.data(), pcm.size(), FALSE, TRUE);
  ps_end_utt(ps);
  Path path;
  for (ps_seg_t* seg = ps_seg_iter(ps); seg; seg = ps_seg_next(seg)) {
    int32 a = 0, l = 0, b = 0, sf = 0, ef = 0;
    ps_seg_prob(seg, &a, &l, &b);
    ps_seg_frames(seg, &sf, &ef);
    if (sf < 0 || ef < sf) continue;
    if (path.score.size() < size_t(ef) + 1) path.score.resize(size_t(ef) + 1, 0.0), path.speech.resize(size_t(ef) + 1, 0);
    const std::string name = ps_seg_word(seg);
    const bool speech = tokens.count(name) > 0 || name.rfind(kLoopWord, 0) == 0;  // not silence or a filler
    const double perFrame = 1024.0 * logmath_log_to_ln(ps_get_logmath(ps), a) / double(ef - sf + 1);
    for (int32 f = sf; f <= ef; ++f) path.score[size_t(f)] = perFrame, path.speech[size_t(f)] = speech;
  }
  return path;
}

// The words and phones of the last search's best path (the alignment), with their times.
void readAlignedPath(ps_decoder_t* ps, const std::map<std::string, Token>& tokens, const std::vector<std::string>& words, Alignment& out) {
  constexpr double kFrame = 0.01;  // PocketSphinx frames are 10 ms
  for (ps_seg_t* seg = ps_seg_iter(ps); seg; seg = ps_seg_next(seg)) {
    int sf = 0, ef = 0;
    ps_seg_frames(seg, &sf, &ef);
    const double start = sf * kFrame, end = (ef + 1) * kFrame;
    const auto it = tokens.find(ps_seg_word(seg));
    if (it == tokens.end()) {
      out.phones.push_back({"SIL", start, end, -1});  // <sil>, fillers
      continue;
    }
    const Token& t = it->second;
    out.phones.push_back({t.phone, start, end, int32_t(t.word)});
    if (out.words.size() == t.word) out.words.push_back({words[t.word], start, end});
    if (out.words.size() == t.word + 1) out.words.back().end = end;
  }
}

// The judgment over the frames the free loop calls speech (silence fits both paths alike).
AlignmentScore judgeAlignment(const Path& aligned, const Path& free, const Alignment& out) {
  AlignmentScore j;
  const size_t frames = std::min(free.score.size(), aligned.score.size());
  double gap = 0.0;
  size_t speechFrames = 0;
  for (size_t f = 0; f < frames; ++f)
    if (free.speech[f]) ++speechFrames, gap += free.score[f] - aligned.score[f];
  j.acousticGap = speechFrames ? gap / double(speechFrames) : 0.0;
  size_t implausible = 0;
  for (size_t w = 0; w < out.words.size(); ++w) {
    size_t phones = 0;
    for (const anim::PhoneTiming& p : out.phones) phones += p.word == int32_t(w);
    const double perPhone = (out.words[w].end - out.words[w].start) / double(std::max<size_t>(phones, 1));
    implausible += perPhone < kMinPhoneSeconds || perPhone > kMaxPhoneSeconds;
  }
  j.implausibleShare = double(implausible) / double(out.words.size());
  j.score = std::clamp(0.5 - j.acousticGap / 2.0 - j.implausibleShare / 2.0, 0.0, 1.0);
  return j;
}

}  // namespace

Alignment alignTranscript(std::span<const float> mono, double sampleRate, const std::string& transcript) {
  Alignment out;
  const std::vector<std::string> words = transcriptWords(transcript);
  if (words.empty()) throw Error(Exit::DataErr, "transcript: no words to align (expected text such as \"set white with p two soon\")");
  if (dictionary().empty()) throw Error(Exit::Software, kModelDir + "/en-us/cmudict-en-us.dict: cannot read the pronouncing dictionary (install pocketsphinx-en-us)");
  const Recogniser r = startRecogniser();
  const TranscriptGrammar grammar = transcriptGrammar(words, out.guessed);
  addGrammarWords(r.ps.get(), grammar, words);
  setGrammar(r, grammar.text, "align");
  setGrammar(r, phoneLoopGrammar(), "free");
  const std::vector<int16_t> pcm = to16k(mono, sampleRate);
  // The alignment first: the acoustic model's running cepstral mean carries into the next utterance.
  const Path aligned = decodePath(r.ps.get(), pcm, "align", grammar.tokens);
  readAlignedPath(r.ps.get(), grammar.tokens, words, out);
  if (out.words.size() != words.size())
    throw Error(Exit::DataErr, "transcript: the audio could not be aligned to \"" + transcript.substr(0, 60) +
                                   "\" (the speech recogniser found no path through its words)");
  const Path free = decodePath(r.ps.get(), pcm, "free", grammar.tokens);
  out.judged = judgeAlignment(aligned, free, out);
  return out;
}

// GRID .align files: "<start> <end> <word>" in 1/1000 of a 25 fps frame (40 us units).
std::vector<AlignedWord> readGridAlign(const std::string& file) {
  std::istringstream in(readInputFile(file, "alignment file"));
  std::vector<AlignedWord> out;
  long start = 0, end = 0;
  std::string word;
  size_t line = 0;
  std::string text;
  while (std::getline(in, text)) {
    ++line;
    if (text.empty()) continue;
    std::istringstream fields(text);
    if (!(fields >> start >> end >> word)) throw Error(Exit::DataErr, file + ": line " + std::to_string(line) + ": expected \"<start> <end> <word>\"");
    if (word != "sil" && word != "sp") out.push_back({word, double(start) * 0.04 / 1000.0, double(end) * 0.04 / 1000.0});
  }
  return out;
}


std::string readTranscriptFile(const std::string& file) { return readInputFile(file, "transcript file"); }

}  // namespace prosody::jobs
