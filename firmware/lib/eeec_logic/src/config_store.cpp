#include "config_store.h"

namespace eeec {

const uint8_t ConfigStore::MAX_KEYS;
const uint8_t ConfigStore::NOT_FOUND;

ConfigStore::ConfigStore(const ConfigSchema& schema)
    : schema_(&schema),
      count_(schema.key_count > MAX_KEYS ? MAX_KEYS : schema.key_count),
      generation_(0) {
    reset_defaults();
}

void ConfigStore::reset_defaults() {
    for (uint8_t i = 0; i < MAX_KEYS; ++i) {
        values_[i] = 0;
        if (i < count_) {
            ConfigKeySpec s;
            schema_->spec(schema_->key_at(i), &s);
            values_[i] = s.def;
        }
    }
    ++generation_;
}

uint8_t ConfigStore::index_of(uint8_t key) const {
    for (uint8_t i = 0; i < count_; ++i) {
        if (schema_->key_at(i) == key) { return i; }
    }
    return NOT_FOUND;
}

int32_t ConfigStore::get(uint8_t key) const {
    const uint8_t i = index_of(key);
    return i == NOT_FOUND ? 0 : values_[i];
}

bool ConfigStore::spec(uint8_t key, ConfigKeySpec* out) const {
    if (!has(key)) { return false; }
    schema_->spec(key, out);
    return true;
}

uint8_t ConfigStore::check(uint8_t key, int32_t value, uint8_t* conflict_key) const {
    ConfigKeySpec s;
    if (!spec(key, &s)) { return CFG_UNKNOWN_KEY; }
    if (value < s.min || value > s.max) { return CFG_OUT_OF_RANGE; }
    if (schema_->allowed && !schema_->allowed(key, value)) { return CFG_NOT_ALLOWED; }
    uint8_t other = key;
    if (schema_->consistent && !schema_->consistent(*this, key, value, &other)) {
        if (conflict_key) { *conflict_key = other; }
        return CFG_CONFLICT;
    }
    return CFG_OK;
}

uint8_t ConfigStore::set(uint8_t key, int32_t value, uint8_t* conflict_key) {
    const uint8_t r = check(key, value, conflict_key);
    if (r == CFG_OK) {
        values_[index_of(key)] = value;
        ++generation_;
    }
    return r;
}

}  // namespace eeec
