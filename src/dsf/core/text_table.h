// Plain-text tables and numbers of the `dsf` listings and reports: the
// config keys (DescribeFields), the environments and learner kinds, a
// sweep's results (SweepResultsTable).
#ifndef DSF_CORE_TEXT_TABLE_H_
#define DSF_CORE_TEXT_TABLE_H_

#include <string>
#include <vector>

namespace dsf {

// Rows as lines indented by two blanks, every column but the last padded
// to its widest cell and followed by two blanks; rows may differ in
// length. With trim_trailing_blanks a line whose last cells are empty ends
// at its last non-blank character; without it the padding stays.
std::string TextTable(const std::vector<std::vector<std::string>>& rows,
                      bool trim_trailing_blanks = true);

// x as printf's "%g": at most 6 significant digits, no trailing zeros.
std::string ShortNumber(double x);

}  // namespace dsf

#endif  // DSF_CORE_TEXT_TABLE_H_
