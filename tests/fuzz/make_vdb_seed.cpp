// Writes the VDB seed of the fuzz_vdb target (not part of the build: OpenVDB's file
// writer is all it needs). usage: make_vdb_seed OUT.vdb
//   g++ -std=c++20 make_vdb_seed.cpp -lopenvdb -ltbb -lImath-3_1 -o make_vdb_seed
// One 3 x 2 x 2 float grid with a non-unit voxel size. No zlib/blosc (only the active-mask
// scheme, which drops inactive values, keeping the seed ~10 KB) so mutations reach the
// tree parser rather than failing in a decompressor.
#include <openvdb/openvdb.h>

int main(int argc, char** argv) {
  if (argc != 2) return 2;
  openvdb::initialize();
  auto grid = openvdb::FloatGrid::create(0.0f);
  grid->setName("density");
  grid->setTransform(openvdb::math::Transform::createLinearTransform(2.0));
  auto acc = grid->getAccessor();
  for (int k = 0; k < 2; ++k)
    for (int j = 0; j < 2; ++j)
      for (int i = 0; i < 3; ++i) acc.setValue(openvdb::Coord(i, j, k), float(i + 10 * j + 100 * k));
  openvdb::io::File file(argv[1]);
  file.setCompression(openvdb::io::COMPRESS_ACTIVE_MASK);
  file.write({grid});
  file.close();
  return 0;
}
