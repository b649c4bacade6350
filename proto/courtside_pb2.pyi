from google.protobuf.internal import containers as _containers
from google.protobuf.internal import enum_type_wrapper as _enum_type_wrapper
from google.protobuf import descriptor as _descriptor
from google.protobuf import message as _message
from collections.abc import Iterable as _Iterable, Mapping as _Mapping
from typing import ClassVar as _ClassVar, Optional as _Optional, Union as _Union

DESCRIPTOR: _descriptor.FileDescriptor

class SchemaVersion(int, metaclass=_enum_type_wrapper.EnumTypeWrapper):
    __slots__ = ()
    SCHEMA_VERSION_UNSPECIFIED: _ClassVar[SchemaVersion]
    SCHEMA_VERSION_CURRENT: _ClassVar[SchemaVersion]
    SCHEMA_VERSION_2: _ClassVar[SchemaVersion]
    SCHEMA_VERSION_3: _ClassVar[SchemaVersion]
    SCHEMA_VERSION_4: _ClassVar[SchemaVersion]
    SCHEMA_VERSION_5: _ClassVar[SchemaVersion]

class TrackStatus(int, metaclass=_enum_type_wrapper.EnumTypeWrapper):
    __slots__ = ()
    TRACK_STATUS_TENTATIVE: _ClassVar[TrackStatus]
    TRACK_STATUS_CONFIRMED: _ClassVar[TrackStatus]
    TRACK_STATUS_LOST: _ClassVar[TrackStatus]
    TRACK_STATUS_REGAINED: _ClassVar[TrackStatus]
    TRACK_STATUS_LEFT: _ClassVar[TrackStatus]

class PoseState(int, metaclass=_enum_type_wrapper.EnumTypeWrapper):
    __slots__ = ()
    POSE_STATE_UNSPECIFIED: _ClassVar[PoseState]
    POSE_STATE_ESTIMATED: _ClassVar[PoseState]
    POSE_STATE_NOT_ESTIMATED: _ClassVar[PoseState]
    POSE_STATE_POINTS_ONLY: _ClassVar[PoseState]
    POSE_STATE_IMAGES_ONLY: _ClassVar[PoseState]
    POSE_STATE_IMPLAUSIBLE: _ClassVar[PoseState]

class EventType(int, metaclass=_enum_type_wrapper.EnumTypeWrapper):
    __slots__ = ()
    EVENT_TYPE_UNSPECIFIED: _ClassVar[EventType]
    EVENT_TYPE_LOST: _ClassVar[EventType]
    EVENT_TYPE_REGAINED: _ClassVar[EventType]
    EVENT_TYPE_ENTERED: _ClassVar[EventType]
    EVENT_TYPE_LEFT: _ClassVar[EventType]

class ErrorCode(int, metaclass=_enum_type_wrapper.EnumTypeWrapper):
    __slots__ = ()
    ERROR_CODE_UNSPECIFIED: _ClassVar[ErrorCode]
    ERROR_CODE_MALFORMED: _ClassVar[ErrorCode]
    ERROR_CODE_UNSUPPORTED: _ClassVar[ErrorCode]
    ERROR_CODE_UNAUTHORIZED: _ClassVar[ErrorCode]
    ERROR_CODE_BAD_REQUEST: _ClassVar[ErrorCode]
    ERROR_CODE_NOT_REPLAY: _ClassVar[ErrorCode]
    ERROR_CODE_INTERNAL: _ClassVar[ErrorCode]

class Channel(int, metaclass=_enum_type_wrapper.EnumTypeWrapper):
    __slots__ = ()
    CHANNEL_UNSPECIFIED: _ClassVar[Channel]
    CHANNEL_FRAMES: _ClassVar[Channel]
    CHANNEL_STATS: _ClassVar[Channel]
    CHANNEL_EVENTS: _ClassVar[Channel]
SCHEMA_VERSION_UNSPECIFIED: SchemaVersion
SCHEMA_VERSION_CURRENT: SchemaVersion
SCHEMA_VERSION_2: SchemaVersion
SCHEMA_VERSION_3: SchemaVersion
SCHEMA_VERSION_4: SchemaVersion
SCHEMA_VERSION_5: SchemaVersion
TRACK_STATUS_TENTATIVE: TrackStatus
TRACK_STATUS_CONFIRMED: TrackStatus
TRACK_STATUS_LOST: TrackStatus
TRACK_STATUS_REGAINED: TrackStatus
TRACK_STATUS_LEFT: TrackStatus
POSE_STATE_UNSPECIFIED: PoseState
POSE_STATE_ESTIMATED: PoseState
POSE_STATE_NOT_ESTIMATED: PoseState
POSE_STATE_POINTS_ONLY: PoseState
POSE_STATE_IMAGES_ONLY: PoseState
POSE_STATE_IMPLAUSIBLE: PoseState
EVENT_TYPE_UNSPECIFIED: EventType
EVENT_TYPE_LOST: EventType
EVENT_TYPE_REGAINED: EventType
EVENT_TYPE_ENTERED: EventType
EVENT_TYPE_LEFT: EventType
ERROR_CODE_UNSPECIFIED: ErrorCode
ERROR_CODE_MALFORMED: ErrorCode
ERROR_CODE_UNSUPPORTED: ErrorCode
ERROR_CODE_UNAUTHORIZED: ErrorCode
ERROR_CODE_BAD_REQUEST: ErrorCode
ERROR_CODE_NOT_REPLAY: ErrorCode
ERROR_CODE_INTERNAL: ErrorCode
CHANNEL_UNSPECIFIED: Channel
CHANNEL_FRAMES: Channel
CHANNEL_STATS: Channel
CHANNEL_EVENTS: Channel

class Envelope(_message.Message):
    __slots__ = ("schema_version", "sequence", "capture_time_us", "send_time_us", "hello", "snapshot", "frame", "stats", "event", "error", "pong", "roster", "subscribe", "ping", "seek")
    SCHEMA_VERSION_FIELD_NUMBER: _ClassVar[int]
    SEQUENCE_FIELD_NUMBER: _ClassVar[int]
    CAPTURE_TIME_US_FIELD_NUMBER: _ClassVar[int]
    SEND_TIME_US_FIELD_NUMBER: _ClassVar[int]
    HELLO_FIELD_NUMBER: _ClassVar[int]
    SNAPSHOT_FIELD_NUMBER: _ClassVar[int]
    FRAME_FIELD_NUMBER: _ClassVar[int]
    STATS_FIELD_NUMBER: _ClassVar[int]
    EVENT_FIELD_NUMBER: _ClassVar[int]
    ERROR_FIELD_NUMBER: _ClassVar[int]
    PONG_FIELD_NUMBER: _ClassVar[int]
    ROSTER_FIELD_NUMBER: _ClassVar[int]
    SUBSCRIBE_FIELD_NUMBER: _ClassVar[int]
    PING_FIELD_NUMBER: _ClassVar[int]
    SEEK_FIELD_NUMBER: _ClassVar[int]
    schema_version: int
    sequence: int
    capture_time_us: int
    send_time_us: int
    hello: Hello
    snapshot: Snapshot
    frame: Frame
    stats: Stats
    event: Event
    error: Error
    pong: Pong
    roster: Roster
    subscribe: Subscribe
    ping: Ping
    seek: Seek
    def __init__(self, schema_version: _Optional[int] = ..., sequence: _Optional[int] = ..., capture_time_us: _Optional[int] = ..., send_time_us: _Optional[int] = ..., hello: _Optional[_Union[Hello, _Mapping]] = ..., snapshot: _Optional[_Union[Snapshot, _Mapping]] = ..., frame: _Optional[_Union[Frame, _Mapping]] = ..., stats: _Optional[_Union[Stats, _Mapping]] = ..., event: _Optional[_Union[Event, _Mapping]] = ..., error: _Optional[_Union[Error, _Mapping]] = ..., pong: _Optional[_Union[Pong, _Mapping]] = ..., roster: _Optional[_Union[Roster, _Mapping]] = ..., subscribe: _Optional[_Union[Subscribe, _Mapping]] = ..., ping: _Optional[_Union[Ping, _Mapping]] = ..., seek: _Optional[_Union[Seek, _Mapping]] = ...) -> None: ...

class Hello(_message.Message):
    __slots__ = ("server_version", "schema_version", "game_id", "court", "rig", "skeleton", "roster", "rate_hz", "is_replay", "start_time_us", "end_time_us", "position_unit_um", "channels")
    SERVER_VERSION_FIELD_NUMBER: _ClassVar[int]
    SCHEMA_VERSION_FIELD_NUMBER: _ClassVar[int]
    GAME_ID_FIELD_NUMBER: _ClassVar[int]
    COURT_FIELD_NUMBER: _ClassVar[int]
    RIG_FIELD_NUMBER: _ClassVar[int]
    SKELETON_FIELD_NUMBER: _ClassVar[int]
    ROSTER_FIELD_NUMBER: _ClassVar[int]
    RATE_HZ_FIELD_NUMBER: _ClassVar[int]
    IS_REPLAY_FIELD_NUMBER: _ClassVar[int]
    START_TIME_US_FIELD_NUMBER: _ClassVar[int]
    END_TIME_US_FIELD_NUMBER: _ClassVar[int]
    POSITION_UNIT_UM_FIELD_NUMBER: _ClassVar[int]
    CHANNELS_FIELD_NUMBER: _ClassVar[int]
    server_version: str
    schema_version: int
    game_id: str
    court: Court
    rig: RigSummary
    skeleton: Skeleton
    roster: _containers.RepeatedCompositeFieldContainer[PlayerProfile]
    rate_hz: float
    is_replay: bool
    start_time_us: int
    end_time_us: int
    position_unit_um: int
    channels: _containers.RepeatedScalarFieldContainer[Channel]
    def __init__(self, server_version: _Optional[str] = ..., schema_version: _Optional[int] = ..., game_id: _Optional[str] = ..., court: _Optional[_Union[Court, _Mapping]] = ..., rig: _Optional[_Union[RigSummary, _Mapping]] = ..., skeleton: _Optional[_Union[Skeleton, _Mapping]] = ..., roster: _Optional[_Iterable[_Union[PlayerProfile, _Mapping]]] = ..., rate_hz: _Optional[float] = ..., is_replay: _Optional[bool] = ..., start_time_us: _Optional[int] = ..., end_time_us: _Optional[int] = ..., position_unit_um: _Optional[int] = ..., channels: _Optional[_Iterable[_Union[Channel, str]]] = ...) -> None: ...

class Court(_message.Message):
    __slots__ = ("name", "length_m", "width_m", "lines", "hoops_mm")
    NAME_FIELD_NUMBER: _ClassVar[int]
    LENGTH_M_FIELD_NUMBER: _ClassVar[int]
    WIDTH_M_FIELD_NUMBER: _ClassVar[int]
    LINES_FIELD_NUMBER: _ClassVar[int]
    HOOPS_MM_FIELD_NUMBER: _ClassVar[int]
    name: str
    length_m: float
    width_m: float
    lines: _containers.RepeatedCompositeFieldContainer[Polyline]
    hoops_mm: _containers.RepeatedScalarFieldContainer[int]
    def __init__(self, name: _Optional[str] = ..., length_m: _Optional[float] = ..., width_m: _Optional[float] = ..., lines: _Optional[_Iterable[_Union[Polyline, _Mapping]]] = ..., hoops_mm: _Optional[_Iterable[int]] = ...) -> None: ...

class Polyline(_message.Message):
    __slots__ = ("xy_mm",)
    XY_MM_FIELD_NUMBER: _ClassVar[int]
    xy_mm: _containers.RepeatedScalarFieldContainer[int]
    def __init__(self, xy_mm: _Optional[_Iterable[int]] = ...) -> None: ...

class RigSummary(_message.Message):
    __slots__ = ("name", "lidars", "cameras")
    NAME_FIELD_NUMBER: _ClassVar[int]
    LIDARS_FIELD_NUMBER: _ClassVar[int]
    CAMERAS_FIELD_NUMBER: _ClassVar[int]
    name: str
    lidars: _containers.RepeatedCompositeFieldContainer[SensorPose]
    cameras: _containers.RepeatedCompositeFieldContainer[SensorPose]
    def __init__(self, name: _Optional[str] = ..., lidars: _Optional[_Iterable[_Union[SensorPose, _Mapping]]] = ..., cameras: _Optional[_Iterable[_Union[SensorPose, _Mapping]]] = ...) -> None: ...

class SensorPose(_message.Message):
    __slots__ = ("id", "model", "position_mm", "image_width", "image_height", "rotation")
    ID_FIELD_NUMBER: _ClassVar[int]
    MODEL_FIELD_NUMBER: _ClassVar[int]
    POSITION_MM_FIELD_NUMBER: _ClassVar[int]
    IMAGE_WIDTH_FIELD_NUMBER: _ClassVar[int]
    IMAGE_HEIGHT_FIELD_NUMBER: _ClassVar[int]
    ROTATION_FIELD_NUMBER: _ClassVar[int]
    id: str
    model: str
    position_mm: _containers.RepeatedScalarFieldContainer[int]
    image_width: int
    image_height: int
    rotation: _containers.RepeatedScalarFieldContainer[float]
    def __init__(self, id: _Optional[str] = ..., model: _Optional[str] = ..., position_mm: _Optional[_Iterable[int]] = ..., image_width: _Optional[int] = ..., image_height: _Optional[int] = ..., rotation: _Optional[_Iterable[float]] = ...) -> None: ...

class Skeleton(_message.Message):
    __slots__ = ("joint_names", "bones", "name")
    JOINT_NAMES_FIELD_NUMBER: _ClassVar[int]
    BONES_FIELD_NUMBER: _ClassVar[int]
    NAME_FIELD_NUMBER: _ClassVar[int]
    joint_names: _containers.RepeatedScalarFieldContainer[str]
    bones: _containers.RepeatedScalarFieldContainer[int]
    name: str
    def __init__(self, joint_names: _Optional[_Iterable[str]] = ..., bones: _Optional[_Iterable[int]] = ..., name: _Optional[str] = ...) -> None: ...

class PlayerProfile(_message.Message):
    __slots__ = ("player_id", "team", "number", "name", "height_m", "build", "skin_rgb", "hair_rgb", "shoe_rgb", "kit_rgb", "shorts_rgb", "bone_length_m", "profile_confidence", "profile_frames")
    PLAYER_ID_FIELD_NUMBER: _ClassVar[int]
    TEAM_FIELD_NUMBER: _ClassVar[int]
    NUMBER_FIELD_NUMBER: _ClassVar[int]
    NAME_FIELD_NUMBER: _ClassVar[int]
    HEIGHT_M_FIELD_NUMBER: _ClassVar[int]
    BUILD_FIELD_NUMBER: _ClassVar[int]
    SKIN_RGB_FIELD_NUMBER: _ClassVar[int]
    HAIR_RGB_FIELD_NUMBER: _ClassVar[int]
    SHOE_RGB_FIELD_NUMBER: _ClassVar[int]
    KIT_RGB_FIELD_NUMBER: _ClassVar[int]
    SHORTS_RGB_FIELD_NUMBER: _ClassVar[int]
    BONE_LENGTH_M_FIELD_NUMBER: _ClassVar[int]
    PROFILE_CONFIDENCE_FIELD_NUMBER: _ClassVar[int]
    PROFILE_FRAMES_FIELD_NUMBER: _ClassVar[int]
    player_id: int
    team: int
    number: int
    name: str
    height_m: float
    build: float
    skin_rgb: int
    hair_rgb: int
    shoe_rgb: int
    kit_rgb: int
    shorts_rgb: int
    bone_length_m: _containers.RepeatedScalarFieldContainer[float]
    profile_confidence: float
    profile_frames: int
    def __init__(self, player_id: _Optional[int] = ..., team: _Optional[int] = ..., number: _Optional[int] = ..., name: _Optional[str] = ..., height_m: _Optional[float] = ..., build: _Optional[float] = ..., skin_rgb: _Optional[int] = ..., hair_rgb: _Optional[int] = ..., shoe_rgb: _Optional[int] = ..., kit_rgb: _Optional[int] = ..., shorts_rgb: _Optional[int] = ..., bone_length_m: _Optional[_Iterable[float]] = ..., profile_confidence: _Optional[float] = ..., profile_frames: _Optional[int] = ...) -> None: ...

class Roster(_message.Message):
    __slots__ = ("players",)
    PLAYERS_FIELD_NUMBER: _ClassVar[int]
    players: _containers.RepeatedCompositeFieldContainer[PlayerProfile]
    def __init__(self, players: _Optional[_Iterable[_Union[PlayerProfile, _Mapping]]] = ...) -> None: ...

class Snapshot(_message.Message):
    __slots__ = ("frame", "stats", "recent_events", "roster")
    FRAME_FIELD_NUMBER: _ClassVar[int]
    STATS_FIELD_NUMBER: _ClassVar[int]
    RECENT_EVENTS_FIELD_NUMBER: _ClassVar[int]
    ROSTER_FIELD_NUMBER: _ClassVar[int]
    frame: Frame
    stats: Stats
    recent_events: _containers.RepeatedCompositeFieldContainer[Event]
    roster: _containers.RepeatedCompositeFieldContainer[PlayerProfile]
    def __init__(self, frame: _Optional[_Union[Frame, _Mapping]] = ..., stats: _Optional[_Union[Stats, _Mapping]] = ..., recent_events: _Optional[_Iterable[_Union[Event, _Mapping]]] = ..., roster: _Optional[_Iterable[_Union[PlayerProfile, _Mapping]]] = ...) -> None: ...

class Frame(_message.Message):
    __slots__ = ("frame_id", "players")
    FRAME_ID_FIELD_NUMBER: _ClassVar[int]
    PLAYERS_FIELD_NUMBER: _ClassVar[int]
    frame_id: int
    players: _containers.RepeatedCompositeFieldContainer[PlayerState]
    def __init__(self, frame_id: _Optional[int] = ..., players: _Optional[_Iterable[_Union[PlayerState, _Mapping]]] = ...) -> None: ...

class PlayerState(_message.Message):
    __slots__ = ("player_id", "status", "position_mm", "velocity_mm_s", "yaw_mrad", "size_mm", "joints_mm", "joint_confidence", "score", "pose_state", "identity_id")
    PLAYER_ID_FIELD_NUMBER: _ClassVar[int]
    STATUS_FIELD_NUMBER: _ClassVar[int]
    POSITION_MM_FIELD_NUMBER: _ClassVar[int]
    VELOCITY_MM_S_FIELD_NUMBER: _ClassVar[int]
    YAW_MRAD_FIELD_NUMBER: _ClassVar[int]
    SIZE_MM_FIELD_NUMBER: _ClassVar[int]
    JOINTS_MM_FIELD_NUMBER: _ClassVar[int]
    JOINT_CONFIDENCE_FIELD_NUMBER: _ClassVar[int]
    SCORE_FIELD_NUMBER: _ClassVar[int]
    POSE_STATE_FIELD_NUMBER: _ClassVar[int]
    IDENTITY_ID_FIELD_NUMBER: _ClassVar[int]
    player_id: int
    status: TrackStatus
    position_mm: _containers.RepeatedScalarFieldContainer[int]
    velocity_mm_s: _containers.RepeatedScalarFieldContainer[int]
    yaw_mrad: int
    size_mm: _containers.RepeatedScalarFieldContainer[int]
    joints_mm: _containers.RepeatedScalarFieldContainer[int]
    joint_confidence: bytes
    score: float
    pose_state: PoseState
    identity_id: int
    def __init__(self, player_id: _Optional[int] = ..., status: _Optional[_Union[TrackStatus, str]] = ..., position_mm: _Optional[_Iterable[int]] = ..., velocity_mm_s: _Optional[_Iterable[int]] = ..., yaw_mrad: _Optional[int] = ..., size_mm: _Optional[_Iterable[int]] = ..., joints_mm: _Optional[_Iterable[int]] = ..., joint_confidence: _Optional[bytes] = ..., score: _Optional[float] = ..., pose_state: _Optional[_Union[PoseState, str]] = ..., identity_id: _Optional[int] = ...) -> None: ...

class Stats(_message.Message):
    __slots__ = ("frame_id", "players", "clock")
    FRAME_ID_FIELD_NUMBER: _ClassVar[int]
    PLAYERS_FIELD_NUMBER: _ClassVar[int]
    CLOCK_FIELD_NUMBER: _ClassVar[int]
    frame_id: int
    players: _containers.RepeatedCompositeFieldContainer[PlayerStatsMsg]
    clock: GameClock
    def __init__(self, frame_id: _Optional[int] = ..., players: _Optional[_Iterable[_Union[PlayerStatsMsg, _Mapping]]] = ..., clock: _Optional[_Union[GameClock, _Mapping]] = ...) -> None: ...

class GameClock(_message.Message):
    __slots__ = ("period", "periods", "period_length_s", "elapsed_s", "running", "ended", "in_play", "counts_down", "offset_s", "sport")
    PERIOD_FIELD_NUMBER: _ClassVar[int]
    PERIODS_FIELD_NUMBER: _ClassVar[int]
    PERIOD_LENGTH_S_FIELD_NUMBER: _ClassVar[int]
    ELAPSED_S_FIELD_NUMBER: _ClassVar[int]
    RUNNING_FIELD_NUMBER: _ClassVar[int]
    ENDED_FIELD_NUMBER: _ClassVar[int]
    IN_PLAY_FIELD_NUMBER: _ClassVar[int]
    COUNTS_DOWN_FIELD_NUMBER: _ClassVar[int]
    OFFSET_S_FIELD_NUMBER: _ClassVar[int]
    SPORT_FIELD_NUMBER: _ClassVar[int]
    period: int
    periods: int
    period_length_s: float
    elapsed_s: float
    running: bool
    ended: bool
    in_play: bool
    counts_down: bool
    offset_s: float
    sport: str
    def __init__(self, period: _Optional[int] = ..., periods: _Optional[int] = ..., period_length_s: _Optional[float] = ..., elapsed_s: _Optional[float] = ..., running: _Optional[bool] = ..., ended: _Optional[bool] = ..., in_play: _Optional[bool] = ..., counts_down: _Optional[bool] = ..., offset_s: _Optional[float] = ..., sport: _Optional[str] = ...) -> None: ...

class PlayerStatsMsg(_message.Message):
    __slots__ = ("player_id", "playing_time_s", "distance_m", "speed_mps", "mean_speed_mps", "top_speed_mps", "sprint_distance_m", "sprint_time_s", "sprint_count", "jog_time_s", "accelerations", "decelerations", "metres_per_minute", "mean_position", "zone_time_s", "zone_distance_m", "heatmap_nx", "heatmap_ny", "heatmap", "identity_id")
    class ZoneTimeSEntry(_message.Message):
        __slots__ = ("key", "value")
        KEY_FIELD_NUMBER: _ClassVar[int]
        VALUE_FIELD_NUMBER: _ClassVar[int]
        key: str
        value: float
        def __init__(self, key: _Optional[str] = ..., value: _Optional[float] = ...) -> None: ...
    class ZoneDistanceMEntry(_message.Message):
        __slots__ = ("key", "value")
        KEY_FIELD_NUMBER: _ClassVar[int]
        VALUE_FIELD_NUMBER: _ClassVar[int]
        key: str
        value: float
        def __init__(self, key: _Optional[str] = ..., value: _Optional[float] = ...) -> None: ...
    PLAYER_ID_FIELD_NUMBER: _ClassVar[int]
    PLAYING_TIME_S_FIELD_NUMBER: _ClassVar[int]
    DISTANCE_M_FIELD_NUMBER: _ClassVar[int]
    SPEED_MPS_FIELD_NUMBER: _ClassVar[int]
    MEAN_SPEED_MPS_FIELD_NUMBER: _ClassVar[int]
    TOP_SPEED_MPS_FIELD_NUMBER: _ClassVar[int]
    SPRINT_DISTANCE_M_FIELD_NUMBER: _ClassVar[int]
    SPRINT_TIME_S_FIELD_NUMBER: _ClassVar[int]
    SPRINT_COUNT_FIELD_NUMBER: _ClassVar[int]
    JOG_TIME_S_FIELD_NUMBER: _ClassVar[int]
    ACCELERATIONS_FIELD_NUMBER: _ClassVar[int]
    DECELERATIONS_FIELD_NUMBER: _ClassVar[int]
    METRES_PER_MINUTE_FIELD_NUMBER: _ClassVar[int]
    MEAN_POSITION_FIELD_NUMBER: _ClassVar[int]
    ZONE_TIME_S_FIELD_NUMBER: _ClassVar[int]
    ZONE_DISTANCE_M_FIELD_NUMBER: _ClassVar[int]
    HEATMAP_NX_FIELD_NUMBER: _ClassVar[int]
    HEATMAP_NY_FIELD_NUMBER: _ClassVar[int]
    HEATMAP_FIELD_NUMBER: _ClassVar[int]
    IDENTITY_ID_FIELD_NUMBER: _ClassVar[int]
    player_id: int
    playing_time_s: float
    distance_m: float
    speed_mps: float
    mean_speed_mps: float
    top_speed_mps: float
    sprint_distance_m: float
    sprint_time_s: float
    sprint_count: int
    jog_time_s: float
    accelerations: int
    decelerations: int
    metres_per_minute: float
    mean_position: _containers.RepeatedScalarFieldContainer[float]
    zone_time_s: _containers.ScalarMap[str, float]
    zone_distance_m: _containers.ScalarMap[str, float]
    heatmap_nx: int
    heatmap_ny: int
    heatmap: _containers.RepeatedScalarFieldContainer[float]
    identity_id: int
    def __init__(self, player_id: _Optional[int] = ..., playing_time_s: _Optional[float] = ..., distance_m: _Optional[float] = ..., speed_mps: _Optional[float] = ..., mean_speed_mps: _Optional[float] = ..., top_speed_mps: _Optional[float] = ..., sprint_distance_m: _Optional[float] = ..., sprint_time_s: _Optional[float] = ..., sprint_count: _Optional[int] = ..., jog_time_s: _Optional[float] = ..., accelerations: _Optional[int] = ..., decelerations: _Optional[int] = ..., metres_per_minute: _Optional[float] = ..., mean_position: _Optional[_Iterable[float]] = ..., zone_time_s: _Optional[_Mapping[str, float]] = ..., zone_distance_m: _Optional[_Mapping[str, float]] = ..., heatmap_nx: _Optional[int] = ..., heatmap_ny: _Optional[int] = ..., heatmap: _Optional[_Iterable[float]] = ..., identity_id: _Optional[int] = ...) -> None: ...

class Event(_message.Message):
    __slots__ = ("type", "player_id", "frame_id", "time_us", "position_mm", "detail")
    TYPE_FIELD_NUMBER: _ClassVar[int]
    PLAYER_ID_FIELD_NUMBER: _ClassVar[int]
    FRAME_ID_FIELD_NUMBER: _ClassVar[int]
    TIME_US_FIELD_NUMBER: _ClassVar[int]
    POSITION_MM_FIELD_NUMBER: _ClassVar[int]
    DETAIL_FIELD_NUMBER: _ClassVar[int]
    type: EventType
    player_id: int
    frame_id: int
    time_us: int
    position_mm: _containers.RepeatedScalarFieldContainer[int]
    detail: str
    def __init__(self, type: _Optional[_Union[EventType, str]] = ..., player_id: _Optional[int] = ..., frame_id: _Optional[int] = ..., time_us: _Optional[int] = ..., position_mm: _Optional[_Iterable[int]] = ..., detail: _Optional[str] = ...) -> None: ...

class Error(_message.Message):
    __slots__ = ("code", "message", "field", "fatal")
    CODE_FIELD_NUMBER: _ClassVar[int]
    MESSAGE_FIELD_NUMBER: _ClassVar[int]
    FIELD_FIELD_NUMBER: _ClassVar[int]
    FATAL_FIELD_NUMBER: _ClassVar[int]
    code: ErrorCode
    message: str
    field: str
    fatal: bool
    def __init__(self, code: _Optional[_Union[ErrorCode, str]] = ..., message: _Optional[str] = ..., field: _Optional[str] = ..., fatal: _Optional[bool] = ...) -> None: ...

class Pong(_message.Message):
    __slots__ = ("client_time_us", "server_receive_time_us", "nonce")
    CLIENT_TIME_US_FIELD_NUMBER: _ClassVar[int]
    SERVER_RECEIVE_TIME_US_FIELD_NUMBER: _ClassVar[int]
    NONCE_FIELD_NUMBER: _ClassVar[int]
    client_time_us: int
    server_receive_time_us: int
    nonce: int
    def __init__(self, client_time_us: _Optional[int] = ..., server_receive_time_us: _Optional[int] = ..., nonce: _Optional[int] = ...) -> None: ...

class Subscribe(_message.Message):
    __slots__ = ("channels", "player_ids", "max_rate_hz", "token", "joints_off")
    CHANNELS_FIELD_NUMBER: _ClassVar[int]
    PLAYER_IDS_FIELD_NUMBER: _ClassVar[int]
    MAX_RATE_HZ_FIELD_NUMBER: _ClassVar[int]
    TOKEN_FIELD_NUMBER: _ClassVar[int]
    JOINTS_OFF_FIELD_NUMBER: _ClassVar[int]
    channels: _containers.RepeatedScalarFieldContainer[Channel]
    player_ids: _containers.RepeatedScalarFieldContainer[int]
    max_rate_hz: float
    token: str
    joints_off: bool
    def __init__(self, channels: _Optional[_Iterable[_Union[Channel, str]]] = ..., player_ids: _Optional[_Iterable[int]] = ..., max_rate_hz: _Optional[float] = ..., token: _Optional[str] = ..., joints_off: _Optional[bool] = ...) -> None: ...

class Ping(_message.Message):
    __slots__ = ("client_time_us", "nonce")
    CLIENT_TIME_US_FIELD_NUMBER: _ClassVar[int]
    NONCE_FIELD_NUMBER: _ClassVar[int]
    client_time_us: int
    nonce: int
    def __init__(self, client_time_us: _Optional[int] = ..., nonce: _Optional[int] = ...) -> None: ...

class Seek(_message.Message):
    __slots__ = ("time_us", "relative_us", "speed", "pause", "resume", "token")
    TIME_US_FIELD_NUMBER: _ClassVar[int]
    RELATIVE_US_FIELD_NUMBER: _ClassVar[int]
    SPEED_FIELD_NUMBER: _ClassVar[int]
    PAUSE_FIELD_NUMBER: _ClassVar[int]
    RESUME_FIELD_NUMBER: _ClassVar[int]
    TOKEN_FIELD_NUMBER: _ClassVar[int]
    time_us: int
    relative_us: int
    speed: float
    pause: bool
    resume: bool
    token: str
    def __init__(self, time_us: _Optional[int] = ..., relative_us: _Optional[int] = ..., speed: _Optional[float] = ..., pause: _Optional[bool] = ..., resume: _Optional[bool] = ..., token: _Optional[str] = ...) -> None: ...
