// eeec_codec_tool: the C++ codec on the command line, for cross-language tests and field use.
//
//   eeec_codec_tool encode              stdin lines "Message sender seq field=value ..." -> frame hex per line
//                                       ("error: ..." line if a name is unknown or the frame does not fit)
//   eeec_codec_tool decode              raw bytes on stdin -> one JSON line per valid frame, then a
//                                       {"counters": ...} line
//   eeec_codec_tool seed DIR            write the golden frames to DIR (libFuzzer seed corpus)
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "eeec_protocol_reflect.h"
#include "golden_vectors.h"

using namespace eeec::proto;

namespace {

int cmd_encode() {
    char line[1024];
    while (fgets(line, sizeof line, stdin)) {
        char* argv[64];
        int argc = 0;
        for (char* tok = strtok(line, " \t\r\n"); tok && argc < 64; tok = strtok(0, " \t\r\n")) argv[argc++] = tok;
        if (argc == 0) continue;
        if (argc < 3) {
            printf("error: need 'Message sender seq field=value...'\n");
            continue;
        }
        uint8_t out[MAX_ENCODED];
        const char* bad = 0;
        size_t n = encode_by_name(argv[0], argc - 3, argv + 3, static_cast<uint8_t>(strtoul(argv[1], 0, 0)),
                                  static_cast<uint8_t>(strtoul(argv[2], 0, 0)), out, sizeof out, &bad);
        if (n == 0) {
            printf("error: unknown %s\n", bad ? bad : "?");
            continue;
        }
        for (size_t i = 0; i < n; ++i) printf("%02x", out[i]);
        printf("\n");
    }
    return 0;
}

int cmd_decode() {
    FrameDecoder dec;
    int c;
    while ((c = getchar()) != EOF) {
        if (dec.feed(static_cast<uint8_t>(c))) {
            print_frame_json(stdout, dec);
            printf("\n");
        }
    }
    const DecoderCounters& k = dec.counters();
    printf("{\"counters\": {\"frames_ok\": %lu, \"crc_errors\": %lu, \"cobs_errors\": %lu, \"length_errors\": %lu, "
           "\"oversize\": %lu, \"schema_mismatches\": %lu, \"unknown_ids\": %lu, \"invalid_fields\": %lu, "
           "\"seq_gaps\": %lu, \"seq_lost\": %lu, \"resyncs\": %lu}, \"last_foreign_schema\": %u}\n",
           static_cast<unsigned long>(k.frames_ok), static_cast<unsigned long>(k.crc_errors),
           static_cast<unsigned long>(k.cobs_errors), static_cast<unsigned long>(k.length_errors),
           static_cast<unsigned long>(k.oversize), static_cast<unsigned long>(k.schema_mismatches),
           static_cast<unsigned long>(k.unknown_ids), static_cast<unsigned long>(k.invalid_fields),
           static_cast<unsigned long>(k.seq_gaps), static_cast<unsigned long>(k.seq_lost),
           static_cast<unsigned long>(k.resyncs), static_cast<unsigned>(dec.last_foreign_schema()));
    return 0;
}

int write_file(const char* dir, const char* name, const uint8_t* p, size_t n) {
    char path[512];
    snprintf(path, sizeof path, "%s/%s", dir, name);
    FILE* f = fopen(path, "wb");
    if (!f) {
        perror(path);
        return 1;
    }
    fwrite(p, 1, n, f);
    fclose(f);
    return 0;
}

int cmd_seed(const char* dir) {
    using namespace eeec::golden;
    int rc = 0;
    rc |= write_file(dir, "sonar_readings", sonar_readings_frame, sizeof sonar_readings_frame);
    rc |= write_file(dir, "motor_command", motor_command_frame, sizeof motor_command_frame);
    rc |= write_file(dir, "motor_status", motor_status_frame, sizeof motor_status_frame);
    rc |= write_file(dir, "link_counters", link_counters_frame, sizeof link_counters_frame);
    for (size_t i = 0; i < bad_frame_count; ++i) rc |= write_file(dir, bad_frames[i].name, bad_frames[i].bytes, bad_frames[i].len);
    for (size_t i = 0; i < stream_count; ++i) rc |= write_file(dir, streams[i].name, streams[i].bytes, streams[i].len);
    return rc;
}

}  // namespace

int main(int argc, char** argv) {
    if (argc >= 2 && strcmp(argv[1], "encode") == 0) return cmd_encode();
    if (argc >= 2 && strcmp(argv[1], "decode") == 0) return cmd_decode();
    if (argc >= 3 && strcmp(argv[1], "seed") == 0) return cmd_seed(argv[2]);
    fprintf(stderr, "usage: %s encode | decode | seed DIR   (schema 0x%08lx)\n", argv[0],
            static_cast<unsigned long>(SCHEMA_HASH));
    return 2;
}
