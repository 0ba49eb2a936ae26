// Format dispatch: extensions, unknown formats, unreadable paths.
#include <gtest/gtest.h>

#include "io_test_util.h"
#include "surfwrap/io/volume_io.h"

using namespace surfwrap;
using namespace iotest;

TEST(VolumeIo, FileExtensionHandlesCompoundAndCase) {
  EXPECT_EQ(fileExtension("/a/b/Brain.NII.GZ"), ".nii.gz");
  EXPECT_EQ(fileExtension("x.nii"), ".nii");
  EXPECT_EQ(fileExtension("dir.d/noext"), "");
  EXPECT_EQ(fileExtension("survey.SEGY"), ".segy");
  EXPECT_EQ(fileExtension(".hidden"), "");
  EXPECT_EQ(fileExtension("a.tar.gz"), ".gz");
}

TEST(VolumeIo, UnknownExtensionListsSupportedFormats) {
  TempDir tmp;
  writeText(tmp.file("image.png"), "not a volume");
  const std::string msg = errorOf<UnsupportedError>([&] { readVolume(tmp.file("image.png")); });
  EXPECT_NE(msg.find("'.png'"), std::string::npos) << msg;
  EXPECT_NE(msg.find(".nii.gz"), std::string::npos) << msg;
  EXPECT_NE(msg.find(".mha"), std::string::npos) << msg;
  Volume v({2, 2, 2}, VoxelType::UInt8);
  const std::string w = errorOf<UnsupportedError>([&] { writeVolume(tmp.file("out.tiff"), v); });
  EXPECT_NE(w.find(".nrrd"), std::string::npos) << w;
}

TEST(VolumeIo, UnreadablePathGivesIoErrorWithReason) {
  TempDir tmp;
  std::string msg = errorOf<IoError>([&] { readVolume(tmp.file("missing.nii.gz")); });
  EXPECT_NE(msg.find("No such file or directory"), std::string::npos) << msg;
  EXPECT_NE(msg.find("missing.nii.gz"), std::string::npos) << msg;
  Volume v({2, 2, 2}, VoxelType::UInt8);
  msg = errorOf<IoError>([&] { writeVolume(tmp.file("no/such/dir/out.nii"), v); });
  EXPECT_NE(msg.find("No such file or directory"), std::string::npos) << msg;
}
