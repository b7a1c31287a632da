#include "viewer_page.hpp"

#include <nlohmann/json.hpp>
#include <cstddef>
#include <stdexcept>

// viewer/embed_template.cmake's generated source (library sm_viewer_template).
namespace sm::viewer_embedded {
extern const char kTemplate[];
extern const std::size_t kTemplateSize;
extern const char kMissing[];
}  // namespace sm::viewer_embedded

namespace sm {
namespace {
constexpr std::string_view kMarker = "@SM_VIEWER_DATA@";
}  // namespace

std::string_view viewer_template() { return {viewer_embedded::kTemplate, viewer_embedded::kTemplateSize}; }

std::string_view viewer_template_missing() { return viewer_embedded::kMissing; }

std::string base64_encode(std::string_view bytes) {
  static constexpr char kAlphabet[] = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  out.reserve((bytes.size() + 2) / 3 * 4);
  size_t i = 0;
  for (; i + 2 < bytes.size(); i += 3) {
    const unsigned v = static_cast<unsigned char>(bytes[i]) << 16 | static_cast<unsigned char>(bytes[i + 1]) << 8 |
                       static_cast<unsigned char>(bytes[i + 2]);
    out += {kAlphabet[v >> 18], kAlphabet[v >> 12 & 63], kAlphabet[v >> 6 & 63], kAlphabet[v & 63]};
  }
  if (i + 1 == bytes.size()) {
    const unsigned v = static_cast<unsigned char>(bytes[i]) << 16;
    out += {kAlphabet[v >> 18], kAlphabet[v >> 12 & 63], '=', '='};
  } else if (i + 2 == bytes.size()) {
    const unsigned v = static_cast<unsigned char>(bytes[i]) << 16 | static_cast<unsigned char>(bytes[i + 1]) << 8;
    out += {kAlphabet[v >> 18], kAlphabet[v >> 12 & 63], kAlphabet[v >> 6 & 63], '='};
  }
  return out;
}

std::string viewer_page_html(std::string_view tmpl, const ViewerPage& page) {
  const size_t at = tmpl.find(kMarker);
  if (at == std::string_view::npos || tmpl.find(kMarker, at + 1) != std::string_view::npos)
    throw std::invalid_argument("viewer template: the data marker " + std::string(kMarker) + " must occur exactly once");
  const RenderOptions& c = page.camera;
  nlohmann::json data = {{"title", page.title},
                         {"morph", base64_encode(page.morph_glb)},
                         {"camera",
                          {{"view_direction", c.view_direction},
                           {"up", c.up},
                           {"field_of_view_deg", c.field_of_view_deg},
                           {"margin", c.margin}}},
                         {"details", page.details}};
  if (!page.sphere_a_glb.empty()) data["sphere_a"] = base64_encode(page.sphere_a_glb);
  if (!page.sphere_b_glb.empty()) data["sphere_b"] = base64_encode(page.sphere_b_glb);
  // '<' appears only inside JSON strings, where "\u003c" is the same text: no "</script" or "<!--"
  // can end or change the script element.
  const std::string json = data.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
  std::string html;
  html.reserve(tmpl.size() + json.size() + 64);
  html.append(tmpl.substr(0, at));
  for (const char ch : json) {
    if (ch == '<') html += "\\u003c";
    else html += ch;
  }
  html.append(tmpl.substr(at + kMarker.size()));
  return html;
}

}  // namespace sm
