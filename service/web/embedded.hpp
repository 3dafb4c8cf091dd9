// The web page's files (service/web/*.html, *.js, *.css), compiled into the binary by
// schemas/embed.cmake so that `boxdem serve` shows its page with no path to find at run time.
#pragma once
#include <string>
#include <string_view>
#include <vector>

namespace boxdem::web {
// Text of the asset `name` (e.g. "app.js"); throws std::out_of_range if absent.
std::string_view get(const std::string& name);
std::vector<std::string> names();
}  // namespace boxdem::web
