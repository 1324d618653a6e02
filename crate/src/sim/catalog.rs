//! Room types, object classes and the paper's target lists (SPEC §2).
//!
//! Class ids are stable: they index the encoder's supervision and the word-vector table, so new
//! classes are only ever appended.

use serde::{Deserialize, Serialize};

/// The four AI2-THOR room types of the paper.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RoomType {
    Kitchen,
    LivingRoom,
    Bedroom,
    Bathroom,
}

impl RoomType {
    pub const ALL: [RoomType; 4] = [
        RoomType::Kitchen,
        RoomType::LivingRoom,
        RoomType::Bedroom,
        RoomType::Bathroom,
    ];

    /// Snake-case name used in files, flags and JSON keys.
    pub fn name(self) -> &'static str {
        match self {
            RoomType::Kitchen => "kitchen",
            RoomType::LivingRoom => "living_room",
            RoomType::Bedroom => "bedroom",
            RoomType::Bathroom => "bathroom",
        }
    }

    /// Human-readable name for tables and pictures.
    pub fn title(self) -> &'static str {
        match self {
            RoomType::Kitchen => "Kitchen",
            RoomType::LivingRoom => "Living room",
            RoomType::Bedroom => "Bedroom",
            RoomType::Bathroom => "Bathroom",
        }
    }

    pub fn parse(s: &str) -> Result<RoomType, String> {
        let norm = s.trim().to_ascii_lowercase().replace(['-', ' '], "_");
        RoomType::ALL
            .into_iter()
            .find(|r| r.name() == norm || (norm == "living" && *r == RoomType::LivingRoom))
            .ok_or_else(|| {
                format!(
                    "unknown room type '{s}' (expected kitchen, living_room, bedroom or bathroom)"
                )
            })
    }

    pub fn index(self) -> usize {
        self as usize
    }

    /// The paper's target classes for this room type (SPEC §2), in the paper's order.
    pub fn targets(self) -> &'static [ObjectClass] {
        use ObjectClass::*;
        match self {
            RoomType::Kitchen => &[
                Toaster,
                Microwave,
                Fridge,
                CoffeeMachine,
                GarbageCan,
                Box,
                Bowl,
            ],
            RoomType::LivingRoom => &[Pillow, Laptop, Television, GarbageCan, Box, Bowl],
            RoomType::Bedroom => &[HousePlant, Lamp, Book, AlarmClock],
            RoomType::Bathroom => &[Sink, ToiletPaper, SoapBottle, LightSwitch],
        }
    }
}

macro_rules! object_classes {
    ($($name:ident => $label:literal),* $(,)?) => {
        /// Every class of thing the simulator places. Structure first, then furniture, then
        /// the paper's targets; the order is part of the generator version.
        #[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
        pub enum ObjectClass { $($name),* }

        impl ObjectClass {
            pub const ALL: &'static [ObjectClass] = &[$(ObjectClass::$name),*];

            /// AI2-THOR's class name (CamelCase), used in files and for word vectors.
            pub fn name(self) -> &'static str {
                match self { $(ObjectClass::$name => stringify!($name)),* }
            }

            /// Plain words for the class, as a word-vector model should read them.
            pub fn words(self) -> &'static str {
                match self { $(ObjectClass::$name => $label),* }
            }
        }
    };
}

object_classes! {
    Floor => "floor",
    Wall => "wall",
    Ceiling => "ceiling",
    Door => "door",
    Window => "window",
    Painting => "painting",
    Rug => "rug",
    CounterTop => "counter top",
    Cabinet => "cabinet",
    Stove => "stove",
    KitchenSink => "kitchen sink",
    DiningTable => "dining table",
    Chair => "chair",
    Sofa => "sofa",
    ArmChair => "armchair",
    CoffeeTable => "coffee table",
    TvStand => "tv stand",
    Shelf => "shelf",
    FloorLamp => "floor lamp",
    Bed => "bed",
    Nightstand => "nightstand",
    Dresser => "dresser",
    Desk => "desk",
    Toilet => "toilet",
    Bathtub => "bathtub",
    Vanity => "vanity",
    Mirror => "mirror",
    Towel => "towel",
    BathMat => "bath mat",
    Toaster => "toaster",
    Microwave => "microwave",
    Fridge => "fridge",
    CoffeeMachine => "coffee machine",
    GarbageCan => "garbage can",
    Box => "box",
    Bowl => "bowl",
    Pillow => "pillow",
    Laptop => "laptop",
    Television => "television",
    HousePlant => "house plant",
    Lamp => "lamp",
    Book => "book",
    AlarmClock => "alarm clock",
    Sink => "sink",
    ToiletPaper => "toilet paper",
    SoapBottle => "soap bottle",
    LightSwitch => "light switch",
}

impl ObjectClass {
    pub fn id(self) -> usize {
        self as usize
    }

    pub fn count() -> usize {
        Self::ALL.len()
    }

    pub fn from_name(s: &str) -> Option<ObjectClass> {
        Self::ALL
            .iter()
            .copied()
            .find(|c| c.name().eq_ignore_ascii_case(s))
    }

    /// True for every class that is a target in some room type.
    pub fn is_target(self) -> bool {
        RoomType::ALL.iter().any(|r| r.targets().contains(&self))
    }

    /// True for the classes a zero-shot episode may ask for: never a training target in any
    /// room type, and a thing one walks up to — not the room's shell (floor, wall, ceiling,
    /// door, window) nor a surface that lines it (counter top, cabinet, rug), which are in
    /// view from almost everywhere.
    pub fn is_zero_shot_target(self) -> bool {
        use ObjectClass::*;
        !self.is_target()
            && !matches!(
                self,
                Floor | Wall | Ceiling | Door | Window | CounterTop | Cabinet | Rug
            )
    }

    /// Every zero-shot target class, in catalogue order.
    pub fn zero_shot_targets() -> Vec<ObjectClass> {
        Self::ALL
            .iter()
            .copied()
            .filter(|c| c.is_zero_shot_target())
            .collect()
    }

    /// A fixed colour per class for the top-down map and legends.
    pub fn map_colour(self) -> [u8; 3] {
        use ObjectClass::*;
        match self {
            Floor => [222, 214, 196],
            Wall => [60, 60, 66],
            Ceiling => [240, 240, 240],
            Door => [150, 100, 50],
            Window => [130, 190, 235],
            Painting => [190, 120, 170],
            Rug => [200, 170, 150],
            CounterTop => [150, 150, 160],
            Cabinet => [170, 140, 105],
            Stove => [90, 90, 95],
            KitchenSink => [175, 195, 210],
            DiningTable => [160, 110, 70],
            Chair => [120, 85, 55],
            Sofa => [95, 120, 160],
            ArmChair => [110, 140, 120],
            CoffeeTable => [140, 100, 70],
            TvStand => [100, 80, 70],
            Shelf => [150, 120, 90],
            FloorLamp => [230, 210, 140],
            Bed => [180, 170, 200],
            Nightstand => [140, 105, 75],
            Dresser => [125, 95, 70],
            Desk => [155, 125, 95],
            Toilet => [235, 235, 240],
            Bathtub => [215, 230, 240],
            Vanity => [185, 160, 130],
            Mirror => [200, 220, 230],
            Towel => [120, 180, 200],
            BathMat => [140, 200, 170],
            Toaster => [230, 40, 40],
            Microwave => [255, 140, 0],
            Fridge => [40, 160, 230],
            CoffeeMachine => [140, 60, 20],
            GarbageCan => [30, 130, 60],
            Box => [210, 170, 60],
            Bowl => [230, 60, 200],
            Pillow => [250, 110, 110],
            Laptop => [60, 60, 200],
            Television => [20, 20, 20],
            HousePlant => [40, 200, 40],
            Lamp => [255, 230, 0],
            Book => [160, 30, 100],
            AlarmClock => [255, 80, 160],
            Sink => [0, 200, 220],
            ToiletPaper => [250, 250, 180],
            SoapBottle => [150, 60, 240],
            LightSwitch => [255, 0, 0],
        }
    }
}

#[cfg(all(test, not(target_arch = "wasm32")))]
mod tests {
    use super::*;

    #[test]
    fn target_lists_are_the_papers() {
        let counts: Vec<usize> = RoomType::ALL.iter().map(|r| r.targets().len()).collect();
        assert_eq!(counts, vec![7, 6, 4, 4]);
        for room in RoomType::ALL {
            for t in room.targets() {
                assert!(t.is_target());
            }
        }
        assert!(!ObjectClass::CounterTop.is_target());
    }

    #[test]
    fn names_round_trip() {
        for &c in ObjectClass::ALL {
            assert_eq!(ObjectClass::from_name(c.name()), Some(c));
        }
        for r in RoomType::ALL {
            assert_eq!(RoomType::parse(r.name()), Ok(r));
        }
        assert!(RoomType::parse("garage").is_err());
    }
}
