/* Internal to the wire codec: the per-message codecs that live in their own
 * files, called by the dispatch in wire.c. Not for use outside common/. */
#ifndef DC_COMMON_WIRE_CODEC_H
#define DC_COMMON_WIRE_CODEC_H

#include "common/bytes.h"
#include "common/wire.h"

dc_wire_status dc_wire_dots_encode(const dc_msg_dots *m, dc_writer *w);
dc_wire_status dc_wire_dots_decode(dc_msg_dots *m, dc_reader *r);
dc_wire_status dc_wire_provision_key_encode(const dc_msg_provision_key *m, dc_writer *w);
dc_wire_status dc_wire_provision_key_decode(dc_msg_provision_key *m, dc_reader *r);
dc_wire_status dc_wire_preview_encode(const dc_msg_preview *m, dc_writer *w);
dc_wire_status dc_wire_preview_decode(dc_msg_preview *m, dc_reader *r);
dc_wire_status dc_wire_preview_chunk_encode(const dc_msg_preview_chunk *m, dc_writer *w);
dc_wire_status dc_wire_preview_chunk_decode(dc_msg_preview_chunk *m, dc_reader *r);

#endif
