# lvt::mcap — the MCAP recording container (https://mcap.dev/spec) written from the public
# specification: record structs and their byte codec, CRC-32, zstd/lz4 chunk compression, a
# crash-safe chunked writer, a reader that recovers cut-off and damaged files, and repair.
# Bytes and records only: no DDS, no logging, no other project library.
lvt_add_library(NAME mcap
  SOURCES crc32.cpp record_codec.cpp compression.cpp writer.cpp reader.cpp reader_pass.cpp
    repair.cpp
  PRIVATE_LIBS PkgConfig::ZSTD PkgConfig::LZ4)
