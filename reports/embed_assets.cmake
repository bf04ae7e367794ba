# Embeds the HTML report's stylesheet and script into a header (run at build time; see CMakeLists.txt).
file(READ "${CSS}" css)
file(READ "${JS}" js)
file(WRITE "${OUT}.tmp" "// generated from reports/assets by embed_assets.cmake — do not edit\n#pragma once\nnamespace finhil::reports {\ninline constexpr const char* kReportCss = R\"FHASSET(${css})FHASSET\";\ninline constexpr const char* kReportJs = R\"FHASSET(${js})FHASSET\";\n}  // namespace finhil::reports\n")
file(RENAME "${OUT}.tmp" "${OUT}")
