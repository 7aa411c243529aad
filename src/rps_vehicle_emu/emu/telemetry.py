"""The telemetry composer: the vehicle's state -> MAVLink messages, in the units and sign
conventions of docs/protocol.md. Pure: it reads the vehicle and encodes; the schedule
(``streams``) decides when, the wire sends.
"""

from __future__ import annotations

import math

from pymavlink.dialects.v20 import common as mavlink

from rps_vehicle_emu.emu.counters import Counters
from rps_vehicle_emu.emu.wire import INT16, INT32, _int, _ms, _us
from rps_vehicle_emu.vehicle.atmosphere import R_AIR_JPKGK, density_kgpm3
from rps_vehicle_emu.vehicle.model import GAMMA, H, V, coefficients, scaled_aero
from rps_gcs.constants import G_MPS2
from rps_vehicle_emu.vehicle.vehicle import Vehicle, VehicleSample

EARTH_RADIUS_M = 6_371_000.0
SENSORS = (mavlink.MAV_SYS_STATUS_SENSOR_3D_GYRO | mavlink.MAV_SYS_STATUS_SENSOR_3D_ACCEL
           | mavlink.MAV_SYS_STATUS_SENSOR_ABSOLUTE_PRESSURE | mavlink.MAV_SYS_STATUS_SENSOR_DIFFERENTIAL_PRESSURE
           | mavlink.MAV_SYS_STATUS_SENSOR_ANGULAR_RATE_CONTROL | mavlink.MAV_SYS_STATUS_SENSOR_ATTITUDE_STABILIZATION)
# A 0 in SYS_STATUS.onboard_control_sensors_health says "error" (common.xml), so a subsystem the
# vehicle does not have reads healthy, as ArduPilot sends its absent fence (GCS_Common.cpp,
# update_sensor_status_flags): MAVProxy's fence module announced "fence breach" at a 0 GEOFENCE
# bit. EXTENSION_USED is a flag of the present word only.
SUBSYSTEMS = sum(bit for bit in mavlink.enums["MAV_SYS_STATUS_SENSOR"]
                 if bit not in (mavlink.MAV_SYS_STATUS_EXTENSION_USED, mavlink.MAV_SYS_STATUS_SENSOR_ENUM_END))
ABSENT = SUBSYSTEMS & ~SENSORS
CAPABILITIES = (mavlink.MAV_PROTOCOL_CAPABILITY_PARAM_FLOAT | mavlink.MAV_PROTOCOL_CAPABILITY_SET_ATTITUDE_TARGET
                | mavlink.MAV_PROTOCOL_CAPABILITY_COMMAND_INT | mavlink.MAV_PROTOCOL_CAPABILITY_MAVLINK2)
# HIGHRES_IMU.fields_updated: acc (0-2), gyro (3-5), abs pressure (9), diff pressure (10),
# pressure alt (11), temperature (12). No magnetometer.
HIGHRES_FIELDS = 0b1_1110_0011_1111


class TelemetryComposer:
    """Builds every stream but HEARTBEAT (the mode's: the personality builds it) from the
    vehicle's current sample. ``tx`` is the wire's encoder; ``position`` the config's
    [position]; ``load_permille`` is set by the shell (CPU load) for SYS_STATUS."""

    def __init__(self, vehicle: Vehicle, tx: mavlink.MAVLink, counters: Counters, position,
                 boot_unix_s: float = 0.0):
        self.vehicle = vehicle
        self.tx = tx
        self.counters = counters
        self.position = position
        self.boot_unix_s = boot_unix_s
        self.load_permille = 0
        # the plant's own sensor models when it has them (a JSBSim aircraft), else our model's
        self.sensors = getattr(vehicle, "sensors", None) or ModelSensors(vehicle)
        self._h0_m = vehicle.x[H]
        self.north_m = 0.0
        self._sample: VehicleSample | None = None
        self._sample_step = -1
        self._builders = {
            mavlink.MAVLINK_MSG_ID_SYS_STATUS: self.sys_status,
            mavlink.MAVLINK_MSG_ID_SYSTEM_TIME: self.system_time,
            mavlink.MAVLINK_MSG_ID_ATTITUDE: self.attitude,
            mavlink.MAVLINK_MSG_ID_ATTITUDE_QUATERNION: self.attitude_quaternion,
            mavlink.MAVLINK_MSG_ID_HIGHRES_IMU: self.highres_imu,
            mavlink.MAVLINK_MSG_ID_SCALED_IMU: self.scaled_imu,
            mavlink.MAVLINK_MSG_ID_RAW_IMU: self.raw_imu,
            mavlink.MAVLINK_MSG_ID_GLOBAL_POSITION_INT: self.global_position_int,
            mavlink.MAVLINK_MSG_ID_LOCAL_POSITION_NED: self.local_position_ned,
            mavlink.MAVLINK_MSG_ID_VFR_HUD: self.vfr_hud,
        }

    def build(self, msg_id: int):
        return self._builders[msg_id]()

    def after_step(self) -> None:
        """Once per plant step: dead-reckon the north position (the model flies a vertical plane)."""
        x = self.vehicle.x
        self.north_m += x[V] * math.cos(x[GAMMA]) * self.vehicle.dt_s

    def sample(self) -> VehicleSample:
        """The vehicle's state now (cached per plant step: several messages share it)."""
        if self._sample is None or self._sample_step != self.vehicle.steps:
            self._sample = self.vehicle.sample()
            self._sample_step = self.vehicle.steps
        return self._sample

    def _accel_mg(self, s: VehicleSample) -> tuple[int, int, int]:
        ax, ay, az = (_int(a / G_MPS2 * 1000.0, *INT16) for a in self.sensors.specific_force_body_mps2(s))
        return ax, ay, az

    def _velocity_ned_mps(self, s: VehicleSample) -> tuple[float, float, float]:
        return s.V_mps * math.cos(s.gamma_rad), 0.0, -s.V_mps * math.sin(s.gamma_rad)

    # ---- message builders (all read the current vehicle sample)

    def sys_status(self):
        c = self.counters
        total = c.rx_frames + c.rx_bad
        drop = _int(1e4 * c.rx_bad / total, 0, 10000) if total else 0
        health = (SENSORS if self.vehicle.is_finite() else 0) | ABSENT
        return self.tx.sys_status_encode(SENSORS, SENSORS, health, _int(self.load_permille, 0, 1000),
                                         65535, -1, -1, drop, c.rx_bad % 65536, 0, 0, 0, 0)

    def system_time(self):
        t = self.vehicle.t_s
        return self.tx.system_time_encode(_int((self.boot_unix_s + t) * 1e6, 0, 2**64 - 1), _ms(t))

    def attitude(self):
        s = self.sample()
        return self.tx.attitude_encode(_ms(s.t_s), 0.0, s.pitch_rad, 0.0, 0.0, s.q_radps, 0.0)

    def attitude_quaternion(self):
        s = self.sample()
        half = 0.5 * s.pitch_rad
        return self.tx.attitude_quaternion_encode(_ms(s.t_s), math.cos(half), 0.0, math.sin(half), 0.0,
                                                  0.0, s.q_radps, 0.0)

    def highres_imu(self):
        s = self.sample()
        ax, ay, az = self.sensors.specific_force_body_mps2(s)
        p_static, p_dyn, temp_c = self.sensors.air_data(s)
        return self.tx.highres_imu_encode(_us(s.t_s), ax, ay, az, 0.0, s.q_radps, 0.0, 0.0, 0.0, 0.0,
                                          p_static, p_dyn, s.H_m, temp_c, HIGHRES_FIELDS)

    def scaled_imu(self):
        s = self.sample()
        ax, ay, az = self._accel_mg(s)
        temp_c = self.sensors.air_data(s)[2]
        return self.tx.scaled_imu_encode(_ms(s.t_s), ax, ay, az, 0, _int(s.q_radps * 1000.0, *INT16), 0,
                                         0, 0, 0, _int(temp_c * 100.0, *INT16) or 1)

    def raw_imu(self):
        # ArduPilot fills RAW_IMU from IMU0 in mG, like SCALED_IMU (GCS_Common.cpp send_raw_imu)
        s = self.sample()
        ax, ay, az = self._accel_mg(s)
        return self.tx.raw_imu_encode(_us(s.t_s), ax, ay, az, 0, _int(s.q_radps * 1000.0, *INT16), 0, 0, 0, 0)

    def global_position_int(self):
        s = self.sample()
        pos = self.position
        lat = pos.lat_deg + math.degrees(self.north_m / EARTH_RADIUS_M)
        vn, ve, vd = self._velocity_ned_mps(s)
        return self.tx.global_position_int_encode(
            _ms(s.t_s), _int(lat * 1e7, *INT32), _int(pos.lon_deg * 1e7, *INT32), _int(s.H_m * 1000.0, *INT32),
            _int((s.H_m - pos.home_alt_m) * 1000.0, *INT32), _int(vn * 100.0, *INT16), _int(ve * 100.0, *INT16),
            _int(vd * 100.0, *INT16), 0)

    def local_position_ned(self):
        s = self.sample()
        vn, ve, vd = self._velocity_ned_mps(s)
        return self.tx.local_position_ned_encode(_ms(s.t_s), self.north_m, 0.0, -(s.H_m - self._h0_m),
                                                 vn, ve, vd)

    def vfr_hud(self):
        s = self.sample()
        throttle = _int(100.0 * self.sensors.throttle_fraction(s), 0, 100)
        return self.tx.vfr_hud_encode(s.V_mps, s.V_mps * math.cos(s.gamma_rad), 0, throttle, s.H_m,
                                      s.V_mps * math.sin(s.gamma_rad))

    def autopilot_version(self):
        return self.tx.autopilot_version_encode(CAPABILITIES, (0 << 24) | (1 << 16), 0, 0, 0,
                                                [0] * 8, [0] * 8, [0] * 8, 0, 0, 0)


class ModelSensors:
    """What our model's sensors read (an accelerometer at the c.g., the model atmosphere's air
    data, the throttle as thrust over its maximum). A plant with its own ``sensors`` attribute
    (``JsbsimVehicle``) supplies these instead."""

    def __init__(self, vehicle: Vehicle):
        self.vehicle = vehicle
        self._aero = scaled_aero(vehicle.params.aero, vehicle.uncertainty)

    def specific_force_body_mps2(self, s: VehicleSample) -> tuple[float, float, float]:
        """What an accelerometer at the c.g. reads, body FRD [m/s^2] (docs/protocol.md).

        The model puts thrust along the velocity (its V-dot is (T - D)/m - g sin(gamma)), lift
        normal to it: in wind axes the specific force is (T - D)/m forward and n_y g up. Rotated
        into body axes by alpha: x = f_w cos(a) + n_y g sin(a), z = -(n_y g cos(a) - f_w sin(a)).
        Level trim: (g sin(alpha), 0, -g cos(alpha)), i.e. zacc ~ -1000 mG."""
        p = self.vehicle.params
        rho = density_kgpm3(p.atmosphere, s.H_m)
        _, cd, _ = coefficients(self._aero, s.alpha_rad, s.elevator_rad, s.mach)
        drag_n = 0.5 * rho * s.V_mps ** 2 * p.airframe.wing_area_m2 * cd
        f_w = (s.thrust_n - drag_n) / p.airframe.mass_kg
        f_n = s.n_y_g * G_MPS2
        ca, sa = math.cos(s.alpha_rad), math.sin(s.alpha_rad)
        return f_w * ca + f_n * sa, 0.0, -(f_n * ca - f_w * sa)

    def air_data(self, s: VehicleSample) -> tuple[float, float, float]:
        """(static pressure hPa, dynamic pressure hPa, temperature degC) of the model atmosphere."""
        atm = self.vehicle.params.atmosphere
        rho = density_kgpm3(atm, s.H_m)
        temp_k = max(atm.sea_level_temp_k - atm.lapse_rate_kpm * min(s.H_m, 11000.0), 150.0)
        return rho * R_AIR_JPKGK * temp_k / 100.0, 0.5 * rho * s.V_mps ** 2 / 100.0, temp_k - 273.15

    def throttle_fraction(self, s: VehicleSample) -> float:
        vmax = self.vehicle.params.speed_hold.thrust_max_n
        return s.thrust_n / vmax if vmax > 0 else 0.0
