#pragma once
/// Packed training windows (PROTOCOL section 6), the whole of the pack library: the file's
/// schema (pack_schema.hpp), packing A-KIT trajectories into a file (pack_writer.hpp) and
/// reading one back, validated, into plain vectors (pack_reader.hpp). The library has no torch.
#include "dvlinit/train/pack_reader.hpp"
#include "dvlinit/train/pack_schema.hpp"
#include "dvlinit/train/pack_writer.hpp"
