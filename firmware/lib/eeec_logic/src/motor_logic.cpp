#include "motor_logic.h"

#include "eeec_time.h"

namespace eeec {

const uint8_t MotorLogic::FULL_BRAKE;

MotorLogic::MotorLogic(const MotorParams& p)
    : params_(p),
      failsafe_(p.command_timeout_ms, p.rearm_min_commands),
      ramp_(p.ramp_up_permille_per_s, p.ramp_down_permille_per_s),
      target_(0),
      last_step_ms_(0),
      stepped_(false) {
    cmd_.mode = MODE_REARM;  // i.e. stopped and braked
    cmd_.throttle_permille = 0;
    cmd_.brake_level = 0;
    out_.pwm_permille = 0;
    out_.reverse = false;
    out_.brake = true;
    out_.brake_level = FULL_BRAKE;
}

void MotorLogic::configure(const MotorParams& p) {
    params_ = p;
    failsafe_.set_command_timeout(p.command_timeout_ms);
    failsafe_.set_rearm_min_commands(p.rearm_min_commands);
    ramp_.set_rates(p.ramp_up_permille_per_s, p.ramp_down_permille_per_s);
}

void MotorLogic::boot(uint32_t now_ms, uint8_t reset_reason) {
    failsafe_.boot(now_ms, reset_reason);
    cmd_.mode = MODE_REARM;
    cmd_.throttle_permille = 0;
    cmd_.brake_level = 0;
    last_step_ms_ = now_ms;
    stepped_ = true;
    hold(FULL_BRAKE);
}

uint8_t MotorLogic::command(const MotorCommandIn& c, uint32_t now_ms) {
    if (c.mode > MODE_REARM) { return CMD_INVALID; }
    failsafe_.on_command(now_ms);
    cmd_ = c;
    if (c.mode == MODE_EMERGENCY_STOP) {
        const bool was_armed = failsafe_.armed();
        failsafe_.request(now_ms);
        hold(FULL_BRAKE);  // at once, not at the next step()
        return was_armed ? CMD_FAILSAFE_ENTERED : CMD_APPLIED;
    }
    if (c.mode == MODE_REARM) {
        const uint8_t r = failsafe_.arm(now_ms);
        if (r == ARM_NO_COMMAND_STREAM) { return CMD_ARM_REFUSED; }
        if (r == ARM_OK) {
            last_step_ms_ = now_ms;
            hold(FULL_BRAKE);
            return CMD_ARMED;
        }
    }
    return CMD_APPLIED;
}

void MotorLogic::hold(uint8_t level) {
    ramp_.reset(0);
    target_ = 0;
    out_.pwm_permille = 0;
    out_.brake = true;
    out_.brake_level = level;
}

MotorOutput MotorLogic::step(uint32_t now_ms) {
    const uint32_t dt = stepped_ ? elapsed(now_ms, last_step_ms_) : 0;
    last_step_ms_ = now_ms;
    stepped_ = true;
    failsafe_.update(now_ms);

    if (!failsafe_.armed() || cmd_.mode == MODE_EMERGENCY_STOP || cmd_.mode == MODE_REARM) {
        hold(FULL_BRAKE);
        return out_;
    }

    const bool braking = cmd_.mode == MODE_BRAKE || cmd_.brake_level > 0;
    int32_t t = braking ? 0 : cmd_.throttle_permille;
    const int32_t cap = params_.max_throttle_permille > 1000 ? 1000 : params_.max_throttle_permille;
    if (t > cap) { t = cap; }
    if (t < -cap) { t = -cap; }
    target_ = static_cast<int16_t>(t);

    const int16_t v = ramp_.step(target_, dt);
    out_.pwm_permille = static_cast<uint16_t>(v < 0 ? -v : v);
    if (v != 0) { out_.reverse = v < 0; }
    // the brake engages only once the motor no longer drives
    out_.brake = braking && v == 0 && cmd_.brake_level > 0;
    out_.brake_level = out_.brake ? cmd_.brake_level : 0;
    return out_;
}

}  // namespace eeec
