#include "jobs/media/output.h"

#include <algorithm>
#include <cctype>
#include <regex>

#include "jobs/base/error.h"

namespace prosody::jobs {

OutputTarget parseOutput(const std::string& out) {
  if (out.empty()) throw Error(Exit::Usage, "--out: expected a .mp4 file or a frame pattern such as frames/%05d.exr");
  std::error_code ec;
  const std::filesystem::path p(out);
  if (out.back() == '/' || std::filesystem::is_directory(p, ec)) return {OutputKind::Exr, p / "%05d.exr"};
  std::string ext = p.extension().string();
  for (char& c : ext) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  if (ext == ".mp4" || ext == ".m4v" || ext == ".mov") {
    if (out.find('%') != std::string::npos) throw Error(Exit::Usage, "--out " + out + ": a video path cannot hold a frame pattern");
    return {ext == ".mov" ? OutputKind::Mov : OutputKind::Mp4, p};
  }
  if (ext == ".glb") return {OutputKind::Glb, p};
  if (ext == ".exr" || ext == ".png") {
    // Exactly one frame-number field in the file name: %d or %0Nd.
    static const std::regex field(R"(%0?[0-9]*d)");
    const std::string name = p.filename().string();
    const auto fields = std::distance(std::sregex_iterator(name.begin(), name.end(), field), std::sregex_iterator());
    const auto percents = std::count(name.begin(), name.end(), '%');
    if (fields != 1 || percents != 1 || p.parent_path().string().find('%') != std::string::npos)
      throw Error(Exit::Usage, "--out " + out + ": a sequence needs one frame-number field in the file name, e.g. frames/%05d" + ext);
    // %0200d printed names cut short, so frames overwrote each other: a frame number has at most
    // 10 digits, and the name must stay within a file system's 255 bytes.
    std::smatch m;
    std::regex_search(name, m, field);
    const std::string digits = m.str().substr(1, m.str().size() - 2);
    const size_t width = digits.empty() ? 0 : std::stoul(digits.size() > 3 ? "999" : digits);
    if (width > 10) throw Error(Exit::Usage, "--out " + out + ": the frame-number field " + m.str() + " is wider than a frame number's 10 digits");
    if (name.size() - m.str().size() + std::max<size_t>(width, 10) > 255)
      throw Error(Exit::Usage, "--out " + out + ": the frame file name would be longer than 255 bytes");
    return {ext == ".exr" ? OutputKind::Exr : OutputKind::Png, p};
  }
  throw Error(Exit::Usage, "--out " + out + ": unknown output kind; use .mp4, .mov (ProRes), .glb, a frames/%05d.exr or frames/%05d.png pattern, or a folder");
}

}  // namespace prosody::jobs
