#pragma once
// Internal: the structure walk readVdb runs before OpenVDB sees a file (vdb.cpp). OpenVDB
// trusts the lengths in a file (a corrupt 32-bit string length makes it allocate up to
// 4 GB); this checks every length, count and offset of the header, the file metadata, the
// grid descriptors and each grid's metadata against the file size. Exposed for the fuzz
// target, which calls OpenVDB itself before the reader.
#include <string>

namespace surfwrap::detail {

/// Throws FormatError naming the bad field (IoError if unreadable, UnsupportedError for
/// file versions outside 220..224); returns for files that are not VDB at all.
void checkVdbStructure(const std::string& path);

}  // namespace surfwrap::detail
