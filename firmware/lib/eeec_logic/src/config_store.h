// Validated key/value configuration (int32 values, sparse uint8 keys).
//
// Each board supplies a schema: which keys it has (the protocol's ConfigKey
// numbers), their range and default, optionally an extra per-value rule and
// a cross-check between keys. A rejected set() changes nothing and says why
// (unknown key, out of range, not an allowed value, conflict with which other
// key), so the board can answer with the key, the value in force and a status.
// Values live in RAM only: every boot starts from the defaults, so a board
// never comes up with a half-remembered experiment.
#ifndef EEEC_CONFIG_STORE_H
#define EEEC_CONFIG_STORE_H

#include <stdint.h>

namespace eeec {

enum ConfigResult {
    CFG_OK = 0,
    CFG_UNKNOWN_KEY = 1,    // not a key of this board
    CFG_OUT_OF_RANGE = 2,   // outside [min, max]
    CFG_NOT_ALLOWED = 3,    // inside the range but refused by the per-value rule
    CFG_CONFLICT = 4,       // inconsistent with another key (see conflict_key)
    // refusals by the board's link policy (link_policy.h), never by the store itself
    CFG_NOT_PERMITTED = 5,  // the sender is not the host
    CFG_LOCKED = 6          // a safety key while the motor board is armed
};

struct ConfigKeySpec {
    int32_t min;
    int32_t max;
    int32_t def;
};

class ConfigStore;

struct ConfigSchema {
    uint8_t key_count;
    // Key number of the index-th setting (index < key_count).
    uint8_t (*key_at)(uint8_t index);
    // Range/default of a key of this board.
    void (*spec)(uint8_t key, ConfigKeySpec* out);
    // Extra per-value rule; null = every value in range is allowed.
    bool (*allowed)(uint8_t key, int32_t value);
    // Whether the store with `key` set to `value` stays consistent; on a
    // conflict sets *other to the clashing key. Null = no cross-key rules.
    bool (*consistent)(const ConfigStore& store, uint8_t key, int32_t value, uint8_t* other);
};

class ConfigStore {
public:
    static const uint8_t MAX_KEYS = 16;
    static const uint8_t NOT_FOUND = 0xFF;

    explicit ConfigStore(const ConfigSchema& schema);

    void reset_defaults();
    uint8_t key_count() const { return count_; }
    uint8_t key_at(uint8_t index) const { return schema_->key_at(index); }
    // Index of a key, NOT_FOUND if the board has no such key.
    uint8_t index_of(uint8_t key) const;
    bool has(uint8_t key) const { return index_of(key) != NOT_FOUND; }

    // Returns a ConfigResult; *conflict_key (if given) gets the clashing key.
    uint8_t set(uint8_t key, int32_t value, uint8_t* conflict_key = 0);
    // Checks without changing anything.
    uint8_t check(uint8_t key, int32_t value, uint8_t* conflict_key = 0) const;
    // Value of `key`, or 0 for an unknown key (check has() first).
    int32_t get(uint8_t key) const;
    bool spec(uint8_t key, ConfigKeySpec* out) const;

    // Bumped on every successful set(); lets the glue re-apply parameters lazily.
    uint16_t generation() const { return generation_; }

private:
    const ConfigSchema* schema_;
    uint8_t count_;
    int32_t values_[MAX_KEYS];
    uint16_t generation_;
};

}  // namespace eeec

#endif
