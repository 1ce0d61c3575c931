/* Test driver for the generated C codec: reads "ID HEXPAYLOAD" lines, decodes, re-encodes, prints hex. */
#include <stdio.h>
#include <string.h>

#include "gs_protocol.h"

static int hexval(char c)
{
    if (c >= '0' && c <= '9') return c - '0';
    if (c >= 'a' && c <= 'f') return c - 'a' + 10;
    return -1;
}

int main(void)
{
    char line[1024];
    while (fgets(line, sizeof line, stdin)) {
        unsigned id;
        char hex[900] = "";
        if (sscanf(line, "%x %899s", &id, hex) < 1) continue;
        if (strcmp(hex, "-") == 0) hex[0] = '\0';
        uint8_t in[GS_MAX_PAYLOAD + 8], out[GS_MAX_PAYLOAD + 8];
        size_t n = strlen(hex) / 2;
        for (size_t i = 0; i < n; i++) in[i] = (uint8_t)(hexval(hex[2 * i]) << 4 | hexval(hex[2 * i + 1]));
        union gs_message m;
        memset(&m, 0xA5, sizeof m); /* decode must set every field it reports */
        int8_t rc = gs_decode_payload((uint8_t)id, &m, in, (uint8_t)n);
        if (rc != GS_DECODE_OK) {
            printf("ERR %d\n", rc);
            continue;
        }
        uint8_t len = gs_encode_payload((uint8_t)id, &m, out);
        for (uint8_t i = 0; i < len; i++) printf("%02x", out[i]);
        printf(len ? "\n" : "-\n");
    }
    return 0;
}
